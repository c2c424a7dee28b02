//! Reading the demonstrations of a task through the runtime, and turning what the runtime
//! finds wrong into diagnostics that point at the file, row and column, or at the part of
//! the task file that asked for a missing column.

use std::path::Path;

use taskc_lang::Span;
use taskc_lang::errors::suggest;
use taskc_runtime::data::{self as rt, ColumnMap, CsvTable, pose_columns};
use taskc_runtime::layout::Layout;
use taskc_runtime::observations::Demonstration;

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
}

fn needs(task: &Task) -> Vec<Need> {
    let mut out = Vec::new();
    for block in &task.blocks {
        for column in &block.columns {
            out.push(Need {
                column: column.name.clone(),
                span: column.span.unwrap_or(block.span),
                needed_by: format!("block `{}`", block.name),
            });
        }
        for column in block.rate_columns.iter().flatten() {
            out.push(Need {
                column: column.name.clone(),
                span: column.span.unwrap_or(block.span),
                needed_by: format!("the rate of block `{}`", block.name),
            });
        }
    }
    for frame in &task.frames {
        if let FrameSource::Columns { prefix, .. } = &frame.source {
            for column in pose_columns(prefix) {
                out.push(Need {
                    column,
                    span: frame.span,
                    needed_by: format!("frame `{}`", frame.name),
                });
            }
        }
    }
    out
}

/// Reads every file; reports each bad file once and returns the demonstrations when all
/// are good.
pub(crate) fn read_all(
    task: &Task,
    files: &[std::path::PathBuf],
    layout: &Layout,
    map: &ColumnMap,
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
    let mut demonstrations = Vec::with_capacity(files.len());
    let mut ok = true;
    for path in files {
        let table = match CsvTable::read(path) {
            Ok(table) => table,
            Err(error) => {
                ok = false;
                report(task, &needs, error, &[], sink);
                continue;
            }
        };
        match rt::demonstration(&table, layout, map, task.dt) {
            Ok(demonstration) => demonstrations.push(demonstration),
            Err(error) => {
                ok = false;
                report(task, &needs, error, &table.header, sink);
            }
        }
    }
    ok.then_some(demonstrations)
}

/// Reports a runtime data error where it is: in the demonstration file when it names a row,
/// else in the task file.
fn report(
    task: &Task,
    needs: &[Need],
    error: rt::DataError,
    header: &[String],
    sink: &mut Sink<'_>,
) {
    use rt::DataError as E;
    let shown = |path: &Path| path.display().to_string();
    let files_span = task.demos.files_span;
    match error {
        E::Unreadable { path, reason } => sink.task(DataError::Unreadable {
            span: files_span,
            path: shown(&path),
            reason,
        }),
        E::TooLarge { path, size } => sink.task(DataError::Resource {
            span: files_span,
            what: format!(
                "`{}` is {size} bytes, more than the {} one demonstration may have",
                shown(&path),
                rt::MAX_FILE_BYTES
            ),
            help: "downsample the recording, or split it into demonstrations".to_string(),
        }),
        E::Empty { path } => sink.in_file(&path, |text| DataError::TooShort {
            span: csv::line(text, 0),
            path: shown(&path),
            reason: "it has a header and no rows".to_string(),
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
            let help = match suggest(&column, header.iter().map(String::as_str)) {
                Some(close) => format!(
                    "the file has `{close}`: did you mean it? Name the columns in `demos {{ columns {{ ... }} }}`"
                ),
                None => format!("the file's columns are {}", quote_some(header)),
            };
            sink.task(DataError::MissingColumn {
                span: need.map_or(files_span, |need| need.span),
                path: shown(&path),
                column,
                needed_by: need.map_or("the task".to_string(), |need| need.needed_by.clone()),
                help,
            });
        }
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
            text: value,
        }),
        E::NotFinite { path, row, column } => sink.in_file(&path, |text| {
            let span = csv::field(text, row, &column);
            DataError::NotANumber {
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
/// (blank lines are skipped, as the reader skips them).
mod csv {
    use taskc_lang::Span;

    /// The span of each non-blank line, without its line break.
    fn lines(text: &str) -> impl Iterator<Item = Span> + '_ {
        let mut start = 0;
        text.split_inclusive('\n').filter_map(move |line| {
            let span = Span::new(start, start + line.trim_end_matches(['\r', '\n']).len());
            start += line.len();
            (!line.trim().is_empty()).then_some(span)
        })
    }

    pub fn line(text: &str, row: usize) -> Span {
        lines(text).nth(row).unwrap_or(Span::new(0, 0))
    }

    /// The span of each comma-separated field of a line.
    fn split(text: &str, line: Span) -> Vec<Span> {
        let mut out = Vec::new();
        let mut start = line.start;
        for field in text[line.start..line.end].split(',') {
            let lead = field.len() - field.trim_start().len();
            out.push(Span::new(start + lead, start + field.trim_end().len()));
            start += field.len() + 1;
        }
        out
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
