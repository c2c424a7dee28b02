//! `taskc sweep TASK [--k LIST|A..B[:STEP]] [--alphas LIST] [--jobs N]
//! [--format table|json|csv] [-o FILE]`: model selection over K and alpha (Fig. 3, and BIC
//! as Sec. IV-B suggests).

use std::path::PathBuf;

use serde_json::json;
use taskc_eval::sweep::{self, SweepEntry, SweepRow};
use taskc_runtime::Coded;

use crate::eval_cmd::parse_alphas;
use crate::output::{Format, table_number};
use crate::pipeline::{Failure, check_outputs, lower};

/// The most combinations one sweep trains.
const MAX_COMBINATIONS: usize = 10_000;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum SweepFormat {
    /// Aligned columns for people; `text` is accepted for the same.
    #[default]
    #[value(alias = "text")]
    Table,
    /// One JSON document: the rows and the indices of the best.
    Json,
    /// One line per combination, with a header.
    Csv,
}

#[derive(clap::Args)]
pub struct Options {
    pub task: PathBuf,
    /// Numbers of components: a list (`5,10,20`) or a range with an optional step
    /// (`5..75:5`, both ends included). Default: the task's `k`.
    #[arg(long = "k", value_name = "LIST|A..B[:STEP]")]
    pub ks: Option<String>,
    /// Tying factors, separated by commas or spaces. Default: the task's `alpha`.
    #[arg(long, allow_hyphen_values = true)]
    pub alphas: Option<String>,
    /// Combinations trained at once, each on one core. Default: every core.
    #[arg(long)]
    pub jobs: Option<usize>,
    #[arg(long, value_enum, default_value_t = SweepFormat::Table)]
    pub format: SweepFormat,
    /// Write the report to this file (atomically) instead of standard output.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

impl Options {
    /// How diagnostics are printed: as JSON lines when the report is JSON.
    pub fn diagnostics(&self) -> Format {
        match self.format {
            SweepFormat::Json => Format::Json,
            SweepFormat::Table | SweepFormat::Csv => Format::Text,
        }
    }
}

/// `--k` as written: `5,10,20`, `"5 10"`, `5..75` or `5..75:5`.
pub fn parse_ks(text: &str) -> Result<Vec<usize>, String> {
    let text = text.trim();
    let number = |part: &str| -> Result<usize, String> {
        let value: usize = part.trim().parse().map_err(|_| {
            format!("--k: `{part}` is not a whole number; write for example 5,10,20 or 5..75:5")
        })?;
        if !(1..=taskc_runtime::caps::MAX_COMPONENTS).contains(&value) {
            return Err(format!(
                "--k has {value}, but a model has 1 to {} components",
                taskc_runtime::caps::MAX_COMPONENTS
            ));
        }
        Ok(value)
    };
    let ks = match text.split_once("..") {
        Some((first, rest)) => {
            let (last, step) = rest.split_once(':').unwrap_or((rest, "1"));
            let (first, last) = (number(first)?, number(last)?);
            let step: usize = step.trim().parse().ok().filter(|s| *s > 0).ok_or_else(|| {
                format!("--k: the step `{step}` is not a whole number above 0; write for example 5..75:5")
            })?;
            if first > last {
                return Err(format!(
                    "--k: the range {first}..{last} is empty; write the smaller number first"
                ));
            }
            (first..=last).step_by(step).collect()
        }
        None => text
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|part| !part.is_empty())
            .map(number)
            .collect::<Result<Vec<_>, _>>()?,
    };
    if ks.is_empty() {
        return Err("--k names no number of components; write for example 5,10,20".to_string());
    }
    Ok(ks)
}

pub fn run(options: &Options) -> Result<(), Failure> {
    let format = options.diagnostics();
    let compiled = lower(&options.task, format)?;
    if let Some(output) = &options.output {
        check_outputs(&compiled.inputs, &[("-o", output)])?;
    }
    let lowered = &compiled.lowered;
    let ks = match &options.ks {
        Some(text) => parse_ks(text)?,
        None => vec![lowered.plan.model.em.k],
    };
    let alphas = match &options.alphas {
        Some(text) => parse_alphas(text)?,
        None => vec![lowered.plan.model.em.alpha],
    };
    let total = ks.len() * alphas.len();
    if total > MAX_COMBINATIONS {
        return Err(format!(
            "--k and --alphas make {total} combinations, but a sweep trains at most {MAX_COMBINATIONS}"
        )
        .into());
    }
    let jobs = match options.jobs {
        Some(0) => return Err("--jobs is 0; give at least 1".to_string().into()),
        Some(jobs) => jobs,
        None => std::thread::available_parallelism().map_or(1, usize::from),
    };
    let bar = crate::progress::Bar::new(total as u64);
    let entries = sweep::sweep(
        &lowered.plan,
        &lowered.program,
        &lowered.demonstrations,
        &ks,
        &alphas,
        jobs,
        &mut |entry: &SweepEntry| bar.advance(&format!("K = {}, alpha = {}", entry.k, entry.alpha)),
    );
    bar.finish();
    let bic_best = sweep::best(&entries, |row| row.bic);
    let test_best = sweep::best(&entries, |row| row.test_mse);
    let marks = |index: usize| -> Vec<&'static str> {
        let mut marks = Vec::new();
        if bic_best == Some(index) {
            marks.push("bic");
        }
        if test_best == Some(index) {
            marks.push("test");
        }
        marks
    };
    let task = &lowered.plan.spec.task;
    let text = match options.format {
        SweepFormat::Table => table(task, &entries, &marks),
        SweepFormat::Csv => csv(&entries, &marks),
        SweepFormat::Json => {
            let rows: Vec<serde_json::Value> = entries
                .iter()
                .enumerate()
                .map(|(index, entry)| json_row(entry, &marks(index)))
                .collect();
            let value = json!({
                "task": task,
                "rows": rows,
                "bic_best": bic_best,
                "test_best": test_best,
            });
            serde_json::to_string_pretty(&value).expect("rows are plain data") + "\n"
        }
    };
    crate::output::emit(options.output.as_deref(), &text)?;
    let failed: Vec<&SweepEntry> = entries.iter().filter(|e| e.result.is_err()).collect();
    if failed.is_empty() {
        return Ok(());
    }
    if format == Format::Text {
        for entry in &failed {
            if let Err(error) = &entry.result {
                compiled.fail(error, format);
            }
        }
    }
    let names: Vec<String> = failed
        .iter()
        .map(|entry| format!("K = {}, alpha = {}", entry.k, entry.alpha))
        .collect();
    eprintln!("error: the sweep failed for {}", names.join("; "));
    Err(Failure::Reported)
}

fn json_row(entry: &SweepEntry, marks: &[&str]) -> serde_json::Value {
    match &entry.result {
        Ok(row) => {
            let mut value = serde_json::to_value(row).expect("rows are plain data");
            value["best"] = json!(marks);
            value
        }
        Err(error) => json!({
            "k": entry.k,
            "alpha": entry.alpha,
            "code": error.code(),
            "error": error.to_string(),
        }),
    }
}

const CSV_HEADER: [&str; 15] = [
    "k",
    "alpha",
    "train_mse",
    "test_mse",
    "cov_params",
    "parameters",
    "log_likelihood",
    "bic",
    "iterations",
    "termination",
    "seconds",
    "correlation",
    "best",
    "code",
    "error",
];

fn csv(entries: &[SweepEntry], marks: &dyn Fn(usize) -> Vec<&'static str>) -> String {
    let bytes = csv_bytes(entries, marks).expect("writing CSV to memory cannot fail");
    String::from_utf8(bytes).expect("every field is UTF-8")
}

/// One record a row, quoted by the csv crate where a field needs it; an error row has its
/// K, alpha, code and message only.
fn csv_bytes(
    entries: &[SweepEntry],
    marks: &dyn Fn(usize) -> Vec<&'static str>,
) -> Result<Vec<u8>, Box<dyn std::error::Error>> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    writer.write_record(CSV_HEADER)?;
    for (index, entry) in entries.iter().enumerate() {
        let mut record: [String; 15] = Default::default();
        record[0] = entry.k.to_string();
        record[1] = entry.alpha.to_string();
        match &entry.result {
            Ok(row) => {
                let values = [
                    row.train_mse.to_string(),
                    row.test_mse.to_string(),
                    row.cov_params.to_string(),
                    row.parameters.to_string(),
                    row.log_likelihood.to_string(),
                    row.bic.to_string(),
                    row.iterations.to_string(),
                    row.termination.clone(),
                    row.seconds.to_string(),
                    joined(&row.correlation, " "),
                    marks(index).join(" "),
                ];
                for (field, value) in record[2..13].iter_mut().zip(values) {
                    *field = value;
                }
            }
            Err(error) => {
                record[13] = error.code().to_string();
                record[14] = error.to_string();
            }
        }
        writer.write_record(&record)?;
    }
    Ok(writer.into_inner()?)
}

fn joined(values: &[f64], separator: &str) -> String {
    values
        .iter()
        .map(f64::to_string)
        .collect::<Vec<_>>()
        .join(separator)
}

/// An error in three significant digits, which a sweep's range of errors needs (1e-5 to 1e-2
/// on the dance), or `—` when there is none.
fn scientific(value: f64) -> String {
    if value.is_finite() {
        format!("{value:>9.3e}")
    } else {
        format!("{:>9}", "—")
    }
}

fn table(task: &str, entries: &[SweepEntry], marks: &dyn Fn(usize) -> Vec<&'static str>) -> String {
    let mut out = format!(
        "task `{task}`: every K and alpha trained on the train split, both splits reproduced\n\n"
    );
    out += "    K  alpha   train MSE    test MSE   cov. params     ln L / N          BIC   iter.  stopped          train s   |M_c|   best\n";
    for (index, entry) in entries.iter().enumerate() {
        let row: &SweepRow = match &entry.result {
            Ok(row) => row,
            Err(error) => {
                out += &format!(
                    "{:>5}  {:<5}   failed: [{}] {error}\n",
                    entry.k,
                    entry.alpha,
                    error.code()
                );
                continue;
            }
        };
        let correlation =
            row.correlation.iter().copied().sum::<f64>() / row.correlation.len().max(1) as f64;
        let line = format!(
            "{:>5}  {:<5}   {}   {}   {:>11}   {}   {}   {:>5}  {:<14}   {:>7.3}   {}   {}",
            row.k,
            row.alpha,
            scientific(row.train_mse),
            scientific(row.test_mse),
            row.cov_params,
            table_number(row.log_likelihood, 10, 3),
            table_number(row.bic, 10, 1),
            row.iterations,
            row.termination,
            row.seconds,
            table_number(correlation, 5, 3),
            marks(index).join(", "),
        );
        out += line.trim_end();
        out.push('\n');
    }
    out += "\nbest: `bic` marks the least BIC, `test` the least test MSE; |M_c| is the mean off-diagonal\n";
    out += "magnitude of Eq. 11's correlation between components, averaged over the frames.\n";
    out
}
