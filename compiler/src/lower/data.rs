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
            for column in pose_columns(prefix) {
                out.push(Need {
                    column,
                    span: frame.span,
                    needed_by: format!("frame `{}`", frame.name),
                    rename: format!("the pose columns are `PREFIX.p.x` .. `PREFIX.q.z`: rename the file's columns, or set `prefix` in frame `{}`", frame.name),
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
            let help = match suggest(&column, header.iter().map(String::as_str)) {
                Some(close) => {
                    format!("the file has `{close}`: did you mean it? To use other names, {rename}")
                }
                None => format!("the file's columns are {}; {rename}", quote_some(header)),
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

    /// The span of each line the CSV reader sees as a record, without its line break: lines
    /// end at `\n`, `\r\n` or `\r`, empty lines are skipped, and a leading byte-order mark
    /// is not part of the header.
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
            if i > start {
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
