//! `taskc plot TASK [--model MODEL]... [--demo N | --frames FILE] [--what LIST]
//! [--dims a,b] [--sweep FILE] [--eval FILE] [-o DIR] [--format text|json]`: the figures of
//! a task as standalone SVG files, and `taskc report ... -o report.html`: the same figures
//! with the task's summary in one self-contained HTML page.

use std::path::{Path, PathBuf};

use serde_json::{Value, json};
use taskc_plot::{Figure, Given, Kind, Request, SweepPoint, TableRow};
use taskc_runtime::data::{CsvTable, frames_of};
use taskc_runtime::frames::FramePoses;
use taskc_runtime::plan::Role;
use taskc_runtime::skill::{self, Skill, situation_of};

use crate::output::{Format, emit, stdout};
use crate::pipeline::{Compiled, Failure, check_outputs, default_model_path, lower, read_model};
use crate::run_cmd::SolverArg;

/// What the figures are drawn from: the arguments `plot` and `report` share.
#[derive(clap::Args)]
pub struct Sources {
    pub task: PathBuf,
    /// The model file (default `<task stem>.model.json` in the current folder); give it
    /// several times to draw their correlations side by side (e.g. alpha = 0 and 1).
    #[arg(long)]
    pub model: Vec<PathBuf>,
    /// Reproduce the situation of demonstration N (default: the first test demonstration,
    /// else the first one).
    #[arg(long, conflicts_with = "frames")]
    pub demo: Option<usize>,
    /// Reproduce in the frames of this CSV (one row, or one per step), from the model's
    /// default start, over the task's horizon.
    #[arg(long)]
    pub frames: Option<PathBuf>,
    /// The two coordinates of 2-D views, by column name (default: the first two position
    /// coordinates).
    #[arg(long, value_name = "A,B", value_delimiter = ',')]
    pub dims: Option<Vec<String>>,
    /// A `taskc sweep --format json` file, for the `sweep` figure.
    #[arg(long, value_name = "FILE")]
    pub sweep: Option<PathBuf>,
    /// A `taskc eval --format json` file, for the `table` figure.
    #[arg(long, value_name = "FILE")]
    pub eval: Option<PathBuf>,
    /// The controller to reproduce with instead of the task's.
    #[arg(long, value_enum)]
    pub solver: Option<SolverArg>,
    /// The figures, comma-separated: frames, model, reproduction, states, durations,
    /// correlation, sweep, table (default: every one that applies).
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub what: Option<Vec<String>>,
}

/// The arguments of `taskc plot`.
#[derive(clap::Args)]
pub struct Options {
    #[command(flatten)]
    pub sources: Sources,
    /// The folder to write the SVG files to (made if missing); default the current one.
    #[arg(short, long, value_name = "DIR")]
    pub output: Option<PathBuf>,
    /// How to list the files written: one a line, or JSON `{"files": [...]}`.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

/// The arguments of `taskc report`.
#[derive(clap::Args)]
pub struct ReportOptions {
    #[command(flatten)]
    pub sources: Sources,
    /// The HTML file to write.
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

pub fn plot(options: &Options) -> Result<(), Failure> {
    let drawn = draw(&options.sources, options.format)?;
    let folder = options.output.clone().unwrap_or_else(|| PathBuf::from("."));
    let paths: Vec<PathBuf> = drawn
        .figures
        .iter()
        .map(|figure| folder.join(format!("{}.svg", figure.kind.name())))
        .collect();
    let outputs: Vec<(&str, &Path)> = paths.iter().map(|path| ("-o", path.as_path())).collect();
    check_outputs(&drawn.inputs, &outputs)?;
    std::fs::create_dir_all(&folder)
        .map_err(|error| format!("cannot make the folder {}: {error}", folder.display()))?;
    for (figure, path) in drawn.figures.iter().zip(&paths) {
        emit(Some(path), &figure.svg)?;
    }
    let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    match options.format {
        Format::Text => stdout(&names.iter().map(|n| format!("{n}\n")).collect::<String>()),
        Format::Json => stdout(
            &(serde_json::to_string_pretty(&json!({ "files": names })).expect("paths") + "\n"),
        ),
    }
    Ok(())
}

pub fn report(options: &ReportOptions) -> Result<(), Failure> {
    let drawn = draw(&options.sources, options.format)?;
    check_outputs(&drawn.inputs, &[("-o", options.output.as_path())])?;
    let lowered = &drawn.compiled.lowered;
    let mut sections = vec![taskc_plot::report::Section {
        heading: "Task".to_string(),
        text: format!("{}\n\n{}", lowered.plan, lowered.program),
    }];
    if let Some((rows, paper)) = &drawn.table {
        sections.push(taskc_plot::report::Section {
            heading: "Table I".to_string(),
            text: table_text(rows, paper),
        });
    }
    if let Some(points) = &drawn.sweep {
        sections.push(taskc_plot::report::Section {
            heading: "Sweep over K and alpha".to_string(),
            text: sweep_text(points),
        });
    }
    let page = taskc_plot::report::html(&lowered.plan.spec.task, &sections, &drawn.figures);
    emit(Some(&options.output), &page)?;
    match options.format {
        Format::Text => stdout(&format!("{}\n", options.output.display())),
        Format::Json => stdout(
            &(serde_json::to_string_pretty(
                &json!({ "files": [options.output.display().to_string()] }),
            )
            .expect("paths")
                + "\n"),
        ),
    }
    Ok(())
}

/// The figures, and what was read to draw them.
struct Drawn {
    compiled: Compiled,
    figures: Vec<Figure>,
    inputs: Vec<PathBuf>,
    sweep: Option<Vec<SweepPoint>>,
    table: Option<(Vec<TableRow>, Vec<TableRow>)>,
}

fn draw(sources: &Sources, format: Format) -> Result<Drawn, Failure> {
    let kinds = match &sources.what {
        Some(names) => Some(parse_what(names)?),
        None => None,
    };
    let mut compiled = lower(&sources.task, format)?;
    if let Some(solver) = sources.solver {
        compiled.lowered.program.controller.solver = solver.solver();
    }
    let lowered = &compiled.lowered;
    let program = &lowered.program;
    let mut inputs = compiled.inputs.clone();
    let sweep = sources
        .sweep
        .as_deref()
        .map(|path| read_json(path).and_then(|v| sweep_points(&v, path)))
        .transpose()?;
    let table = sources
        .eval
        .as_deref()
        .map(|path| {
            read_json(path)
                .and_then(|v| table_rows(&v, path))
                .map(|rows| {
                    let paper: Vec<TableRow> = taskc_eval::table::paper_table(&program.spec.task)
                        .iter()
                        .map(|row| TableRow {
                            alpha: row.alpha,
                            train_mse: row.train_mse,
                            test_mse: row.test_mse,
                        })
                        .collect();
                    (rows, paper)
                })
        })
        .transpose()?;
    inputs.extend(sources.sweep.clone());
    inputs.extend(sources.eval.clone());
    let needs_model = kinds.as_ref().is_none_or(|kinds| {
        kinds
            .iter()
            .any(|kind| !matches!(kind, Kind::Sweep | Kind::Table))
    });
    let model_paths = match (sources.model.is_empty(), needs_model) {
        (true, true) => vec![default_model_path(&sources.task)],
        _ => sources.model.clone(),
    };
    let skills: Vec<Skill> = model_paths
        .iter()
        .map(|path| read_model(path, lowered))
        .collect::<Result<_, _>>()?;
    inputs.extend(model_paths.iter().cloned());
    let model = skills.first().map(|skill| &skill.model);
    let given = match model {
        Some(model) => Some(situation(sources, &compiled, model, &mut inputs)?),
        None => None,
    };
    let training: Vec<_> = lowered
        .plan
        .with_role(&lowered.demonstrations, Role::Train)
        .map_err(|error| error.to_string())?
        .into_iter()
        .map(|(_, demo)| demo)
        .collect();
    let dims = taskc_plot::dims(&program.spec, sources.dims.as_deref())
        .map_err(|error| error.to_string())?;
    let compared = if skills.len() > 1 {
        labels(&model_paths, &skills)
            .into_iter()
            .zip(&skills)
            .map(|(label, skill)| (label, &skill.model))
            .collect()
    } else {
        Vec::new()
    };
    let request = Request {
        program,
        training,
        model,
        compared,
        given,
        sweep: sweep.as_deref(),
        table: table
            .as_ref()
            .map(|(rows, paper)| (rows.as_slice(), paper.as_slice())),
        dims,
    };
    let kinds = kinds.unwrap_or_else(|| request.applicable());
    let figures = request.draw(&kinds).map_err(|error| match error {
        taskc_plot::PlotError::Run(error) => compiled.fail(&error, format),
        other => Failure::Message(other.to_string()),
    })?;
    Ok(Drawn {
        figures,
        inputs,
        sweep,
        table,
        compiled,
    })
}

/// `--what`'s names, each once, in the order of [`Kind::ALL`].
fn parse_what(names: &[String]) -> Result<Vec<Kind>, Failure> {
    let mut kinds = Vec::new();
    for name in names.iter().map(|n| n.trim()).filter(|n| !n.is_empty()) {
        let kind = Kind::from_name(name).ok_or_else(|| {
            let all: Vec<&str> = Kind::ALL.iter().map(|k| k.name()).collect();
            format!(
                "--what: there is no figure `{name}`; the figures are {}",
                all.join(", ")
            )
        })?;
        kinds.push(kind);
    }
    if kinds.is_empty() {
        return Err("--what names no figure".to_string().into());
    }
    kinds.sort();
    kinds.dedup();
    Ok(kinds)
}

/// The situation: --frames FILE from the model's default start over the task's horizon,
/// --demo N, or the first test demonstration (the first one if none is held out).
fn situation<'a>(
    sources: &Sources,
    compiled: &'a Compiled,
    model: &skill::Learned,
    inputs: &mut Vec<PathBuf>,
) -> Result<Given<'a>, Failure> {
    let lowered = &compiled.lowered;
    let program = &lowered.program;
    if let Some(path) = &sources.frames {
        inputs.push(path.clone());
        let table = CsvTable::read(path).map_err(|error| error.to_string())?;
        let frames = frames_of(&table, &program.spec).map_err(|error| error.to_string())?;
        let horizon = program.controller.horizon;
        if let Some(rows) = frames
            .iter()
            .filter_map(|poses| match poses {
                FramePoses::Varying(list) => Some(list.len()),
                FramePoses::Constant(_) => None,
            })
            .min()
            .filter(|&rows| rows < horizon)
        {
            return Err(format!("--frames has {rows} rows for the varying frames, and the task's horizon is {horizon} steps: give one row per step").into());
        }
        let start = skill::default_start(program, model, &frames)
            .map_err(|error| compiled.fail(&error, Format::Text))?;
        return Ok(Given {
            label: format!("the frames of {}", path.display()),
            situation: skill::Situation {
                frames,
                observed: vec![start],
            },
            demonstration: None,
            horizon,
        });
    }
    let number = match sources.demo {
        Some(number) => number,
        None => lowered
            .plan
            .numbers(Role::Test)
            .first()
            .or(lowered.demonstrations.keys().next())
            .copied()
            .ok_or_else(|| {
                "the task has no demonstration to reproduce; give --frames FILE".to_string()
            })?,
    };
    let count = lowered.demonstrations.len();
    let demo = lowered
        .demonstrations
        .get(&number)
        .ok_or_else(|| format!("--demo {number}: the task has demonstrations 1 to {count}"))?;
    Ok(Given {
        label: format!("demonstration {number}"),
        situation: situation_of(demo, 1),
        demonstration: Some(demo),
        horizon: demo.trajectory.ncols(),
    })
}

/// Each model's label in the correlation figure: its alpha, or its file name when two
/// models share an alpha.
fn labels(paths: &[PathBuf], skills: &[Skill]) -> Vec<String> {
    let alphas: Vec<f64> = skills.iter().map(|s| s.model.emissions().alpha).collect();
    let distinct = alphas
        .iter()
        .enumerate()
        .all(|(i, a)| !alphas[..i].contains(a));
    paths
        .iter()
        .zip(&alphas)
        .map(|(path, alpha)| match distinct {
            true => format!("alpha = {alpha}"),
            false => format!("{} (alpha = {alpha})", path.display()),
        })
        .collect()
}

fn read_json(path: &Path) -> Result<Value, Failure> {
    let text = taskc_runtime::input::read_text(path, taskc_runtime::caps::MAX_MODEL_FILE_BYTES)
        .map_err(|error| format!("cannot read {}: {error}", path.display()))?;
    serde_json::from_str(&text)
        .map_err(|error| format!("{}: not JSON: {error}", path.display()).into())
}

/// The trained rows of a sweep's JSON (rows with an `error` are left out).
fn sweep_points(value: &Value, path: &Path) -> Result<Vec<SweepPoint>, Failure> {
    let rows = rows(value, path, "taskc sweep --format json")?;
    rows.iter()
        .filter(|row| row.get("error").is_none())
        .enumerate()
        .map(|(n, row)| {
            let number = |key: &str| row.get(key).and_then(Value::as_f64);
            let bad = || {
                format!(
                    "{}: row {} of `rows` lacks `k`, `alpha`, `train_mse` or `cov_params`",
                    path.display(),
                    n + 1
                )
            };
            Ok(SweepPoint {
                k: row.get("k").and_then(Value::as_u64).ok_or_else(bad)? as usize,
                alpha: number("alpha").ok_or_else(bad)?,
                train_mse: number("train_mse").ok_or_else(bad)?,
                test_mse: number("test_mse"),
                cov_params: row
                    .get("cov_params")
                    .and_then(Value::as_u64)
                    .ok_or_else(bad)? as usize,
            })
        })
        .collect::<Result<Vec<_>, String>>()
        .map_err(Failure::Message)
}

/// The rows of an evaluation's JSON (rows with an `error` are left out).
fn table_rows(value: &Value, path: &Path) -> Result<Vec<TableRow>, Failure> {
    let rows = rows(value, path, "taskc eval --format json")?;
    rows.iter()
        .filter(|row| row.get("error").is_none())
        .enumerate()
        .map(|(n, row)| {
            let number = |key: &str| {
                row.get(key).and_then(Value::as_f64).ok_or_else(|| {
                    format!(
                        "{}: row {} of `rows` has no number `{key}`",
                        path.display(),
                        n + 1
                    )
                })
            };
            Ok(TableRow {
                alpha: number("alpha")?,
                train_mse: number("train_mse")?,
                test_mse: number("test_mse")?,
            })
        })
        .collect::<Result<Vec<_>, String>>()
        .map_err(Failure::Message)
}

fn rows<'v>(value: &'v Value, path: &Path, writer: &str) -> Result<&'v Vec<Value>, Failure> {
    value.get("rows").and_then(Value::as_array).ok_or_else(|| {
        format!(
            "{}: no `rows` array; give the JSON of `{writer}`",
            path.display()
        )
        .into()
    })
}

fn table_text(rows: &[TableRow], paper: &[TableRow]) -> String {
    let mut text = "alpha   train MSE   test MSE".to_string();
    if !paper.is_empty() {
        text += "  |  paper: train MSE   test MSE";
    }
    text += "\n";
    for row in rows {
        text += &format!(
            "{:<5}   {:>9.4}   {:>8.4}",
            row.alpha, row.train_mse, row.test_mse
        );
        if let Some(p) = paper.iter().find(|p| p.alpha == row.alpha) {
            text += &format!("  |  {:>16.4}   {:>8.4}", p.train_mse, p.test_mse);
        }
        text += "\n";
    }
    text
}

fn sweep_text(points: &[SweepPoint]) -> String {
    let mut text = "    K  alpha   train MSE    test MSE   cov. params\n".to_string();
    for p in points {
        let test = p.test_mse.map_or("-".to_string(), |m| format!("{m:.3e}"));
        text += &format!(
            "{:>5}  {:<5}  {:>10.3e}  {:>10}  {:>12}\n",
            p.k, p.alpha, p.train_mse, test, p.cov_params
        );
    }
    text
}
