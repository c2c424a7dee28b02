//! Reading the demonstrations of a task through the runtime, and turning what the runtime
//! finds wrong into diagnostics that point at the file, row and column, or at the part of
//! the task file that asked for a missing column.

use std::path::Path;

use taskc_lang::Span;
use taskc_lang::errors::suggest;
use taskc_runtime::data::{self as rt, CsvTable};
use taskc_runtime::observations::Demonstration;
use taskc_runtime::plan::TaskSpec;

use crate::errors::DataError;
use crate::lower::Sink;
use crate::task::{FrameSource, Task};

/// The most bytes of demonstrations a task may read in all.
pub const MAX_TOTAL_BYTES: u64 = 1 << 31;

/// Where a column is asked for: the span in the task file and what needs it.
struct Need {
    column: String,
    span: Span,
    needed_by: String,
    /// How the task can name another column instead.
    rename: String,
}

fn needs(task: &Task) -> Vec<Need> {
    let mut out = Vec::new();
    for block in &task.blocks {
        for column in &block.columns {
            out.push(Need {
                column: column.name.clone(),
                span: column.span.unwrap_or(block.span),
                needed_by: format!("block `{}`", block.name),
                rename: "name the block's columns in `demos { columns { ... } }`".to_string(),
            });
        }
        for column in block.rate_columns.iter().flatten() {
            out.push(Need {
                column: column.name.clone(),
                span: column.span.unwrap_or(block.span),
                needed_by: format!("the rate of block `{}`", block.name),
                rename: "name the rate columns in `demos { rate_columns { ... } }`, or leave the block out of it to compute its rates".to_string(),
            });
        }
    }
    for frame in &task.frames {
        if let FrameSource::Columns { prefix, .. } = &frame.source {
            for column in frame.kind.columns(prefix, values_acted_on(task, frame)) {
                out.push(Need {
                    column,
                    span: frame.span,
                    needed_by: format!("frame `{}`", frame.name),
                    rename: format!(
                        "rename the file's columns, or set `prefix` in frame `{}`",
                        frame.name
                    ),
                });
            }
        }
    }
    out
}

/// The number of values a frame acts on: an affine frame's d.
fn values_acted_on(task: &Task, frame: &crate::task::Frame) -> usize {
    task.blocks
        .iter()
        .filter(|block| frame.acts_on.contains(&block.name))
        .map(|block| block.space.dim())
        .sum()
}

/// Reads every file; reports each bad file once, and an error of the task file that
/// several files share once, naming them. Returns the demonstrations when all are good.
pub(crate) fn read_all(
    task: &Task,
    files: &[std::path::PathBuf],
    spec: &TaskSpec,
    sink: &mut Sink<'_>,
) -> Option<Vec<Demonstration>> {
    let total: u64 = files
        .iter()
        .filter_map(|path| std::fs::metadata(path).ok())
        .map(|meta| meta.len())
        .sum();
    if total > MAX_TOTAL_BYTES {
        sink.task(DataError::Resource {
            span: task.demos.files_span,
            what: format!("the demonstrations hold {total} bytes, more than {MAX_TOTAL_BYTES}"),
            help: "narrow the pattern, or downsample the recordings".to_string(),
        });
        return None;
    }
    let needs = needs(task);
    let used: Vec<&str> = needs.iter().map(|need| need.column.as_str()).collect();
    let mark = sink.mark();
    let mut shared = Vec::new();
    let mut demonstrations = Vec::with_capacity(files.len());
    let mut ok = true;
    for path in files {
        let table = match CsvTable::read(path) {
            Ok(table) => table,
            Err(error) => {
                ok = false;
                report(task, &needs, error, &[], sink, &mut shared);
                continue;
            }
        };
        if let Some(problem) = time_problem(task.dt, &used, &table) {
            ok = false;
            report_time(task, problem, path, sink, &mut shared);
        }
        match rt::demonstration(&table, spec) {
            // A reproduction starts at the first row and moves on: one row is no motion.
            Ok(demonstration) if demonstration.trajectory.ncols() < 2 => {
                ok = false;
                sink.in_file(path, |text| DataError::TooShort {
                    span: csv::line(text, 1),
                    path: path.display().to_string(),
                    reason: "it has one row, and a demonstration is a motion of at least two"
                        .to_string(),
                });
            }
            Ok(demonstration) => demonstrations.push(demonstration),
            Err(error) => {
                ok = false;
                report(task, &needs, error, &table.header, sink, &mut shared);
            }
        }
    }
    for (offset, error) in shared.into_iter().enumerate() {
        sink.task_at(mark + offset, error);
    }
    ok.then_some(demonstrations)
}

/// Adds an error of the task file to those reported once for all files: to one that differs
/// only in the files it names, or as a new one.
fn share(shared: &mut Vec<DataError>, mut error: DataError) {
    for existing in shared.iter_mut() {
        if same_but_files(existing, &error)
            && let (Some(into), Some(from)) = (paths_of(existing), paths_of(&mut error))
        {
            into.append(from);
            return;
        }
    }
    shared.push(error);
}

/// What to do about a frame's missing columns: the prefix under which the file has columns
/// of the same roles (as `obj.q.w` for `goal.q.w`), else a near-miss of each missing name
/// among the columns the task does not read, of the same role only (`goal.qw` for
/// `goal.q.w`, never `goal.q.x`), else the names to write.
fn frame_column_help(
    frame: &str,
    needed: &[String],
    missing: &[String],
    header: &[String],
    needs: &[Need],
) -> String {
    let roles: Vec<&str> = missing
        .iter()
        .filter_map(|name| {
            name.strip_prefix(frame)
                .and_then(|rest| rest.strip_prefix('.'))
        })
        .collect();
    let mut prefixes: Vec<&str> = header
        .iter()
        .filter_map(|column| {
            roles.iter().find_map(|role| {
                column
                    .strip_suffix(role)
                    .and_then(|prefix| prefix.strip_suffix('.'))
                    .filter(|prefix| !prefix.is_empty() && *prefix != frame)
            })
        })
        .collect();
    prefixes.sort_unstable();
    prefixes.dedup();
    match prefixes.as_slice() {
        [prefix] => {
            return format!(
                "the file has columns of the same role under `{prefix}`: set `prefix = \"{prefix}\"` in frame `{frame}`"
            );
        }
        [_, _, ..] => {
            let listed: Vec<String> = prefixes.iter().map(|p| format!("`{p}`")).collect();
            return format!(
                "the file has columns of the same role under {}: set `prefix` in frame `{frame}` to one of them (a frame of its kind needs all {} columns)",
                listed.join(", "),
                needed.len()
            );
        }
        [] => {}
    }
    let close: Vec<String> = missing
        .iter()
        .filter_map(|name| {
            let role = bare(name.strip_prefix(frame).unwrap_or(name));
            let same_role = unused(header, needs).filter(|column| bare(column).ends_with(&role));
            suggest(name, same_role).map(|column| format!("`{column}` for `{name}`"))
        })
        .collect();
    if close.is_empty() {
        format!(
            "add {} to the file, or set `prefix` in frame `{frame}` to the prefix the file uses",
            quote_some(missing)
        )
    } else {
        format!(
            "there is a column {}: did you mean it? Rename the file's columns, or set `prefix` in frame `{frame}`",
            close.join(", ")
        )
    }
}

/// A column name without separators, to compare roles: `goal.q.w` and `goal_qw` both end
/// in `qw`.
fn bare(name: &str) -> String {
    name.chars().filter(|c| *c != '.' && *c != '_').collect()
}

/// The files an error names, for the errors that can name several.
fn paths_of(error: &mut DataError) -> Option<&mut Vec<String>> {
    match error {
        DataError::Unreadable { paths, .. }
        | DataError::MissingColumn { paths, .. }
        | DataError::MissingFrameColumns { paths, .. }
        | DataError::TimeStep { paths, .. } => Some(paths),
        _ => None,
    }
}

/// Whether two errors say the same of different files.
fn same_but_files(existing: &DataError, new: &DataError) -> bool {
    use DataError as D;
    match (existing, new) {
        (
            D::Unreadable {
                span: a,
                reason: r1,
                ..
            },
            D::Unreadable {
                span: b,
                reason: r2,
                ..
            },
        ) => a == b && r1 == r2,
        (
            D::MissingColumn {
                span: a,
                column: c1,
                needed_by: n1,
                help: h1,
                ..
            },
            D::MissingColumn {
                span: b,
                column: c2,
                needed_by: n2,
                help: h2,
                ..
            },
        ) => a == b && c1 == c2 && n1 == n2 && h1 == h2,
        (
            D::MissingFrameColumns {
                span: a,
                what: m1,
                help: h1,
                ..
            },
            D::MissingFrameColumns {
                span: b,
                what: m2,
                help: h2,
                ..
            },
        ) => a == b && m1 == m2 && h1 == h2,
        (
            D::TimeStep {
                span: a,
                column: c1,
                step: s1,
                ..
            },
            D::TimeStep {
                span: b,
                column: c2,
                step: s2,
                ..
            },
        ) => a == b && c1 == c2 && s1 == s2,
        _ => false,
    }
}

/// Reports a runtime data error where it is: in the demonstration file when it names a row,
/// else in the task file.
fn report(
    task: &Task,
    needs: &[Need],
    error: rt::DataError,
    header: &[String],
    sink: &mut Sink<'_>,
    shared: &mut Vec<DataError>,
) {
    use rt::DataError as E;
    let shown = |path: &Path| path.display().to_string();
    let files_span = task.demos.files_span;
    match error {
        E::Unreadable { path, reason } => share(
            shared,
            DataError::Unreadable {
                span: files_span,
                paths: vec![shown(&path)],
                reason,
            },
        ),
        E::TooLarge { path } => shared.push(DataError::Resource {
            span: files_span,
            what: format!(
                "`{}` holds more than the {} bytes one demonstration may have",
                shown(&path),
                taskc_runtime::caps::MAX_DEMO_FILE_BYTES
            ),
            help: "downsample the recording, or split it into demonstrations".to_string(),
        }),
        E::Empty { path } => sink.in_file(&path, |text| DataError::TooShort {
            span: csv::line(text, 0),
            path: shown(&path),
            reason: if text.trim().is_empty() {
                "it is empty"
            } else {
                "it has a header and no rows"
            }
            .to_string(),
        }),
        E::TooShort { path, rows } => sink.in_file(&path, |text| DataError::TooShort {
            span: csv::line(text, 0),
            path: shown(&path),
            reason: format!("it has {rows} row, and rates are computed from at least two"),
        }),
        E::DuplicateColumn { path, column } => {
            sink.in_file(&path, |text| DataError::DuplicateColumn {
                span: csv::second_header_field(text, &column),
                path: shown(&path),
                column,
            })
        }
        E::MissingColumn { path, column } => {
            let need = needs.iter().find(|need| need.column == column);
            let rename = need.map_or("name the columns in the task", |need| need.rename.as_str());
            let help = match suggest(&column, unused(header, needs)) {
                Some(close) => {
                    format!(
                        "there is a column `{close}`: did you mean it? To use other names, {rename}"
                    )
                }
                None => format!("the columns are {}; {rename}", quote_some(header)),
            };
            share(
                shared,
                DataError::MissingColumn {
                    span: need.map_or(files_span, |need| need.span),
                    paths: vec![shown(&path)],
                    column,
                    needed_by: need.map_or("the task".to_string(), |need| need.needed_by.clone()),
                    help,
                },
            );
        }
        E::MissingFrameColumns {
            path,
            frame,
            kind,
            needed,
            missing,
        } => {
            let span = task
                .frames
                .iter()
                .find(|f| f.name == frame)
                .map_or(files_span, |f| f.span);
            share(
                shared,
                DataError::MissingFrameColumns {
                    span,
                    paths: vec![shown(&path)],
                    help: frame_column_help(&frame, &needed, &missing, header, needs),
                    what: format!(
                        "{} of the {} columns of frame `{frame}`: {}",
                        missing.len(),
                        needed.len(),
                        missing
                            .iter()
                            .map(|m| format!("`{m}`"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                    label: format!(
                        "a {} frame read from columns needs {}",
                        kind.name(),
                        needed.len()
                    ),
                },
            );
        }
        E::Frame {
            path,
            frame,
            row,
            error,
        } => sink.in_file(&path, |text| DataError::FrameValue {
            span: csv::line(text, row),
            path: shown(&path),
            frame,
            row,
            reason: error.to_string(),
        }),
        E::Ragged {
            path,
            row,
            expected,
            found,
        } => sink.in_file(&path, |text| DataError::Ragged {
            span: csv::line(text, row),
            path: shown(&path),
            row,
            expected,
            found,
        }),
        E::NotANumber {
            path,
            row,
            column,
            text: value,
        } => sink.in_file(&path, |text| DataError::NotANumber {
            span: csv::field(text, row, &column),
            path: shown(&path),
            row,
            column,
            help: number_help(&value),
            text: value,
        }),
        E::NotFinite { path, row, column } => sink.in_file(&path, |text| {
            let span = csv::field(text, row, &column);
            let value = text[span.start..span.end].to_string();
            DataError::NotANumber {
                help: number_help(&value),
                text: value,
                span,
                path: shown(&path),
                row,
                column,
            }
        }),
        E::Huge {
            path, row, column, ..
        } => sink.in_file(&path, |text| {
            let span = csv::field(text, row, &column);
            DataError::Huge {
                text: text[span.start..span.end].to_string(),
                span,
                path: shown(&path),
                row,
                column,
            }
        }),
        E::NotUnit {
            path,
            row,
            columns,
            norm,
        } => sink.in_file(&path, |text| {
            let names: Vec<&str> = columns.split(", ").collect();
            DataError::NotUnit {
                span: csv::fields(text, row, &names),
                path: shown(&path),
                row,
                columns,
                norm,
            }
        }),
        E::VaryingFrame { path, frame, row } => {
            sink.in_file(&path, |text| DataError::VaryingFrame {
                span: csv::line(text, row),
                path: shown(&path),
                frame,
                row,
            })
        }
    }
}

/// The columns of a header that the task does not read: a column the task reads is never
/// the one meant for another, so it is no suggestion for a missing one (`goal.q.x` is not
/// meant where `goal.q.w` is missing).
fn unused<'a>(header: &'a [String], needs: &'a [Need]) -> impl Iterator<Item = &'a str> {
    header
        .iter()
        .map(String::as_str)
        .filter(|name| !needs.iter().any(|need| need.column == *name))
}

/// What to write instead of a value that is not a finite number, for the help of E0205.
fn number_help(text: &str) -> String {
    let value = text.trim();
    let gap = "fill the gap, for example by interpolating between the rows around it, or cut the demonstration before it";
    if value.is_empty() {
        return format!("the value is missing: {gap}");
    }
    if let Ok(number) = value.parse::<f64>() {
        let bare = value.trim_start_matches(['+', '-']).to_ascii_lowercase();
        if number.is_nan() || bare == "inf" || bare == "infinity" {
            return format!("`{value}` marks no measurement: {gap}");
        }
        return format!(
            "`{value}` is beyond the range of a 64-bit float, and the values a task reads must be within ±{:e}: check the units of the column, or fix the value",
            rt::MAX_MAGNITUDE
        );
    }
    let (example, looks) = looks_like(value);
    format!(
        "write a plain number such as {example} ({looks}); every column of a demonstration is read as numbers, so remove columns of text from the files or convert them"
    )
}

/// A number to write for a text that is not one, and what the text looks like.
fn looks_like(value: &str) -> (String, String) {
    let inner = value
        .find(['(', '['])
        .zip(value.rfind([')', ']']))
        .filter(|(open, close)| open < close)
        .map(|(open, close)| value[open + 1..close].trim());
    if let Some(inner) = inner.filter(|inner| inner.parse::<f64>().is_ok()) {
        return (
            format!("`{inner}`"),
            format!("`{value}` looks like a value printed by Python or NumPy"),
        );
    }
    let lower = value.to_ascii_lowercase();
    if lower == "true" || lower == "false" {
        return (
            "1 or 0".to_string(),
            "this looks like a boolean".to_string(),
        );
    }
    if let Some((whole, fraction)) = value.split_once(',')
        && [whole.trim_start_matches('-'), fraction]
            .iter()
            .all(|part| !part.is_empty() && part.bytes().all(|b| b.is_ascii_digit()))
    {
        return (
            format!("`{whole}.{fraction}`"),
            "this looks like a decimal comma, and taskc reads a decimal point".to_string(),
        );
    }
    let number_end = value
        .char_indices()
        .rev()
        .map(|(at, c)| at + c.len_utf8())
        .find(|&end| value[..end].parse::<f64>().is_ok());
    if let Some(end) = number_end {
        let unit = value[end..].trim();
        if !unit.is_empty() && unit.chars().all(|c| c.is_alphabetic() || c == '/') {
            return (
                format!("`{}`", &value[..end]),
                format!(
                    "this looks like a number with the unit `{unit}`, and the columns hold numbers alone, in SI units"
                ),
            );
        }
    }
    if value.bytes().any(|b| b.is_ascii_digit()) && value.contains([':', '-', '/']) {
        return (
            "1.0".to_string(),
            "this looks like a date or a time: write times as seconds".to_string(),
        );
    }
    ("1.0".to_string(), "this is text".to_string())
}

/// Names of a time column, compared without case.
const TIME_NAMES: [&str; 3] = ["t", "time", "timestamp"];

/// How far, relative to `dt`, the median step of a time column may be from it.
const STEP_TOLERANCE: f64 = 0.01;

/// The units a time column may hold: a median step of `dt` in any of them agrees.
const TIME_SCALES: [f64; 4] = [1.0, 1e3, 1e6, 1e9];

/// What is wrong with a demonstration's time column.
#[derive(Debug, PartialEq)]
enum TimeProblem {
    /// The column does not increase from row `row - 1` to row `row`.
    NotIncreasing { column: String, row: usize },
    /// The rows are `step` apart, in the median, which does not agree with `dt`.
    Step { column: String, step: f64 },
}

/// Compares a demonstration's time column with `dt`. The time column is the first column
/// named `t`, `time` or `timestamp` (in any case) that the task does not read as a state,
/// rate or frame column; a file without one, or with one row, is not compared.
fn time_problem(dt: f64, used: &[&str], table: &CsvTable) -> Option<TimeProblem> {
    let index = table.header.iter().position(|name| {
        TIME_NAMES.contains(&name.to_ascii_lowercase().as_str()) && !used.contains(&name.as_str())
    })?;
    let column = table.header[index].clone();
    let steps: Vec<f64> = table
        .rows
        .windows(2)
        .map(|pair| pair[1][index] - pair[0][index])
        .collect();
    // A step that is not finite comes from times too large to subtract: not increasing
    // either, as far as anyone can tell.
    if let Some(at) = steps
        .iter()
        .position(|step| !step.is_finite() || *step <= 0.0)
    {
        return Some(TimeProblem::NotIncreasing {
            column,
            row: at + 2,
        });
    }
    let step = median(steps)?;
    let agrees = TIME_SCALES
        .iter()
        .any(|scale| (step - dt * scale).abs() <= STEP_TOLERANCE * dt * scale);
    (!agrees).then_some(TimeProblem::Step { column, step })
}

fn median(mut values: Vec<f64>) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let middle = values.len() / 2;
    Some(if values.len().is_multiple_of(2) {
        (values[middle - 1] + values[middle]) / 2.0
    } else {
        values[middle]
    })
}

/// A measured value with five significant digits, as a person would write it.
fn significant(value: f64) -> String {
    format!("{value:.4e}")
        .parse::<f64>()
        .map_or_else(|_| value.to_string(), |rounded| rounded.to_string())
}

fn report_time(
    task: &Task,
    problem: TimeProblem,
    path: &Path,
    sink: &mut Sink<'_>,
    shared: &mut Vec<DataError>,
) {
    match problem {
        TimeProblem::NotIncreasing { column, row } => {
            sink.in_file(path, |text| DataError::TimeNotIncreasing {
                span: csv::field(text, row, &column),
                path: path.display().to_string(),
                row,
                column,
            })
        }
        TimeProblem::Step { column, step } => {
            let step = significant(step);
            let help = format!(
                "if the rows are {step} s apart, set `dt = {step} s`; if not, resample the demonstrations to one row every {} s, or rename `{column}` if it does not hold the time in seconds",
                task.dt
            );
            share(
                shared,
                DataError::TimeStep {
                    span: sink.dt_span(task.demos.files_span),
                    paths: vec![path.display().to_string()],
                    column,
                    step,
                    dt: task.dt,
                    help,
                },
            );
        }
    }
}

/// Up to eight names, quoted.
fn quote_some(names: &[String]) -> String {
    let shown: Vec<String> = names
        .iter()
        .take(8)
        .map(|name| format!("`{name}`"))
        .collect();
    let more = if names.len() > 8 {
        format!(" and {} more", names.len() - 8)
    } else {
        String::new()
    };
    format!("{}{more}", shown.join(", "))
}

/// Spans in the text of a CSV file: line 0 is the header, line r the r-th row of data
/// (blank lines, and lines of spaces and tabs, are skipped, as the reader skips them).
mod csv {
    use taskc_lang::Span;

    /// The span of each line the CSV reader sees as a record, without its line break: lines
    /// end at `\n`, `\r\n` or `\r`, lines that are empty or hold only spaces and tabs are
    /// skipped, and a leading byte-order mark is not part of the header.
    fn lines(text: &str) -> Vec<Span> {
        let bytes = text.as_bytes();
        let mut out = Vec::new();
        let mut start = if text.starts_with('\u{feff}') { 3 } else { 0 };
        let mut i = start;
        while i <= bytes.len() {
            let end_of_line = i == bytes.len() || bytes[i] == b'\n' || bytes[i] == b'\r';
            if !end_of_line {
                i += 1;
                continue;
            }
            if bytes[start..i].iter().any(|&b| b != b' ' && b != b'\t') {
                out.push(Span::new(start, i));
            }
            i += if bytes.get(i) == Some(&b'\r') && bytes.get(i + 1) == Some(&b'\n') {
                2
            } else {
                1
            };
            start = i;
        }
        out
    }

    pub fn line(text: &str, row: usize) -> Span {
        lines(text).get(row).copied().unwrap_or(Span::new(0, 0))
    }

    /// The span of each comma-separated field of a line, without surrounding spaces. Commas
    /// inside double quotes do not separate fields.
    fn split(text: &str, line: Span) -> Vec<Span> {
        let mut out = Vec::new();
        let mut field_start = line.start;
        let mut quoted = false;
        for (offset, byte) in text[line.start..line.end].bytes().enumerate() {
            match byte {
                b'"' => quoted = !quoted,
                b',' if !quoted => {
                    out.push(trimmed(text, field_start, line.start + offset));
                    field_start = line.start + offset + 1;
                }
                _ => {}
            }
        }
        out.push(trimmed(text, field_start, line.end));
        out
    }

    fn trimmed(text: &str, start: usize, end: usize) -> Span {
        let field = &text[start..end];
        let lead = field.len() - field.trim_start().len();
        Span::new(start + lead, start + lead + field.trim().len())
    }

    fn column_index(text: &str, name: &str) -> Option<usize> {
        let header = line(text, 0);
        split(text, header)
            .iter()
            .position(|span| text[span.start..span.end].trim() == name)
    }

    pub fn field(text: &str, row: usize, column: &str) -> Span {
        let line = line(text, row);
        column_index(text, column)
            .and_then(|index| split(text, line).get(index).copied())
            .unwrap_or(line)
    }

    /// From the first to the last of several fields of one row.
    pub fn fields(text: &str, row: usize, columns: &[&str]) -> Span {
        let first = field(text, row, columns[0]);
        let last = field(text, row, columns[columns.len() - 1]);
        Span::new(first.start.min(last.start), first.end.max(last.end))
    }

    pub fn second_header_field(text: &str, name: &str) -> Span {
        let header = line(text, 0);
        split(text, header)
            .into_iter()
            .filter(|span| text[span.start..span.end].trim() == name)
            .nth(1)
            .unwrap_or(header)
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        #[test]
        fn spans_follow_the_reader_on_awkward_files() {
            // A byte-order mark, CR-only line ends, a blank-only field, non-ASCII text, and a
            // quoted comma.
            let text = "\u{feff}a, ,é\r1,2,3\r\r\"4,5\",  ,ü\n";
            assert_eq!(&text[line(text, 0).start..line(text, 0).end], "a, ,é");
            let span = field(text, 1, "é");
            assert_eq!(&text[span.start..span.end], "3");
            let span = field(text, 2, "é");
            assert_eq!(&text[span.start..span.end], "ü");
            let span = field(text, 2, "a");
            assert_eq!(&text[span.start..span.end], "\"4,5\"");
            let blank = split(text, line(text, 0))[1];
            assert_eq!(blank.start, blank.end);
            assert_eq!(second_header_field(text, "missing"), line(text, 0));
        }

        #[test]
        fn fields_are_found_by_row_and_column() {
            let text = "a, b,c\n1,2,3\n\n4, 5 ,6\r\n";
            let span = field(text, 2, "b");
            assert_eq!(&text[span.start..span.end], "5");
            let span = fields(text, 1, &["a", "c"]);
            assert_eq!(&text[span.start..span.end], "1,2,3");
            assert_eq!(&text[line(text, 2).start..line(text, 2).end], "4, 5 ,6");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_help_for_a_value_that_is_not_a_number_fits_the_text() {
        let help = number_help("np.float64(1.0)");
        assert!(
            help.starts_with("write a plain number such as `1.0` (`np.float64(1.0)` looks like a value printed by Python or NumPy)"),
            "{help}"
        );
        assert!(!help.contains("gap"), "{help}");
        for gap in ["nan", "NaN", "-inf", "Infinity"] {
            let help = number_help(gap);
            assert!(help.contains("fill the gap"), "{gap}: {help}");
        }
        assert!(number_help("").starts_with("the value is missing: fill the gap"));
        let huge = number_help("1e999");
        assert!(
            huge.contains("beyond the range of a 64-bit float") && huge.contains("1e12"),
            "{huge}"
        );
        assert!(number_help("[0.25]").contains("such as `0.25`"));
        assert!(number_help("True").contains("such as 1 or 0 (this looks like a boolean)"));
        assert!(number_help("0,5").contains("such as `0.5` (this looks like a decimal comma"));
        assert!(
            number_help("0.3m")
                .contains("such as `0.3` (this looks like a number with the unit `m`")
        );
        assert!(number_help("12:03:04.5").contains("date or a time"));
        assert!(number_help("reach").contains("such as 1.0 (this is text)"));
    }

    fn table(header: &[&str], rows: &[&[f64]]) -> CsvTable {
        CsvTable {
            path: "d.csv".into(),
            header: header.iter().map(|name| name.to_string()).collect(),
            rows: rows.iter().map(|row| row.to_vec()).collect(),
        }
    }

    #[test]
    fn a_time_column_is_compared_with_dt() {
        let at = |step: f64| -> Vec<Vec<f64>> {
            (0..5).map(|row| vec![row as f64 * step, 1.0]).collect()
        };
        let of = |name: &str, rows: Vec<Vec<f64>>| CsvTable {
            path: "d.csv".into(),
            header: vec![name.to_string(), "x".to_string()],
            rows,
        };
        assert_eq!(time_problem(0.1, &["x"], &of("t", at(0.1))), None);
        assert_eq!(
            time_problem(0.1, &["x"], &of("Time", at(0.05))),
            Some(TimeProblem::Step {
                column: "Time".into(),
                step: 0.05
            })
        );
        // Within 1 %, and in milliseconds or nanoseconds, the steps agree.
        assert_eq!(time_problem(0.1, &["x"], &of("t", at(0.1009))), None);
        assert!(time_problem(0.1, &["x"], &of("t", at(0.1011))).is_some());
        assert_eq!(time_problem(0.1, &["x"], &of("time", at(100.0))), None);
        assert_eq!(time_problem(0.1, &["x"], &of("timestamp", at(1e8))), None);
        // A column the task reads is not a time column, nor is any other name.
        assert_eq!(time_problem(0.1, &["t", "x"], &of("t", at(0.05))), None);
        assert_eq!(time_problem(0.1, &["x"], &of("stamp", at(0.05))), None);
        // One row has no step to compare.
        assert_eq!(
            time_problem(0.1, &["x"], &table(&["t", "x"], &[&[0.0, 1.0]])),
            None
        );
        let repeated = table(&["t", "x"], &[&[0.0, 1.0], &[0.1, 1.0], &[0.1, 1.0]]);
        assert_eq!(
            time_problem(0.1, &["x"], &repeated),
            Some(TimeProblem::NotIncreasing {
                column: "t".into(),
                row: 3
            })
        );
        // The median, not the mean: one long pause does not make the step.
        let mut paused = at(0.1);
        paused[4][0] = 30.0;
        assert_eq!(time_problem(0.1, &["x"], &of("t", paused)), None);
        assert_eq!(significant(0.35 - 0.3), "0.05");
        assert_eq!(significant(1.0 / 30.0), "0.033333");
    }

    #[test]
    fn spans_and_the_reader_agree_on_rows_after_lines_of_spaces() {
        let text = "a,b\n1,2\n  \t\n\n3,x\n";
        let error = CsvTable::parse(Path::new("d.csv"), text).unwrap_err();
        let rt::DataError::NotANumber { row, column, .. } = error else {
            panic!("{error}")
        };
        let span = csv::field(text, row, &column);
        assert_eq!(&text[span.start..span.end], "x");
    }

    fn need(column: &str) -> Need {
        Need {
            column: column.to_string(),
            span: Span::new(0, 0),
            needed_by: "frame `goal`".to_string(),
            rename: String::new(),
        }
    }

    #[test]
    fn a_missing_column_is_never_matched_with_one_the_task_reads() {
        let needs: Vec<Need> = ["goal.q.w", "goal.q.x", "goal.q.y", "x"]
            .iter()
            .map(|column| need(column))
            .collect();
        let header: Vec<String> = ["x", "goal.q.x", "goal.q.y", "goal.qw", "y"]
            .iter()
            .map(|name| name.to_string())
            .collect();
        assert_eq!(
            suggest("goal.q.w", unused(&header, &needs)).as_deref(),
            Some("goal.qw")
        );
        let header: Vec<String> = ["x", "goal.q.x", "goal.q.y"]
            .iter()
            .map(|n| n.to_string())
            .collect();
        assert_eq!(suggest("goal.q.w", unused(&header, &needs)), None);
    }

    #[test]
    fn an_error_shared_by_files_is_reported_once_naming_them() {
        let missing = |path: &str, column: &str| DataError::MissingColumn {
            span: Span::new(1, 2),
            paths: vec![path.to_string()],
            column: column.to_string(),
            needed_by: "frame `goal`".to_string(),
            help: "h".to_string(),
        };
        let mut shared = Vec::new();
        for i in 1..=6 {
            share(&mut shared, missing(&format!("d/demo_{i}.csv"), "goal.q.w"));
        }
        share(&mut shared, missing("d/demo_1.csv", "goal.q.z"));
        assert_eq!(shared.len(), 2);
        let diagnostic = shared.remove(0).into_diagnostic();
        assert_eq!(
            diagnostic.message,
            "`demo_1.csv`, `demo_2.csv` and 4 more in `d` have no column `goal.q.w`"
        );
    }
}
