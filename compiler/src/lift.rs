//! Runtime errors as located diagnostics. A training, reproduction or simulator error says
//! which setting of the task it is about ([`Subject`]); this module finds where the task
//! file writes that setting and puts the error there, with its code. A setting the file
//! leaves out has its default: the diagnostic then points at the section (or the task's
//! name) and says where to write it.

use taskc_lang::{Diagnostic, Entry, Span, Table, Value};
use taskc_runtime::{Coded, Subject};

use crate::check::Compilation;
use crate::source::{FileDiagnostic, FileId, parse_file};

/// `error` located in the task file of `compilation` (its first file).
pub fn lift(error: &dyn Coded, compilation: &Compilation) -> FileDiagnostic {
    let file = FileId(0);
    let ast = parse_file(compilation.file(file)).ast;
    FileDiagnostic {
        file,
        diagnostic: diagnostic(error, &ast),
    }
}

/// `error` as a diagnostic located in `ast`.
pub fn diagnostic(error: &dyn Coded, ast: &Table) -> Diagnostic {
    let subject = error.subject();
    let message = error.to_string();
    let base = Diagnostic::error(error.code(), message);
    match locate(ast, subject) {
        Place::Written(span) => base.with_label(span, written_label(subject)),
        Place::Section(span) => {
            let key = subject.key.unwrap_or(subject.section);
            base.with_label(
                span,
                format!("`{key}` is not written here, so it has its default"),
            )
            .with_help(format!(
                "write `{key}` in `{}` to set it (see docs/errors.md, {})",
                subject.section,
                error.code()
            ))
        }
        Place::Task(span) => base.with_label(span, format!("in this task's `{}`", subject.section)),
    }
}

fn written_label(subject: Subject) -> String {
    match subject.key {
        Some(key) => format!("this `{key}`"),
        None => format!("this `{}`", subject.section),
    }
}

/// Where a subject is in the file.
enum Place {
    /// The key itself (or the section, for a subject that is a section).
    Written(Span),
    /// The section that would hold the key.
    Section(Span),
    /// The task's first line: the section is not written either.
    Task(Span),
}

fn locate(ast: &Table, subject: Subject) -> Place {
    let task_span = ast
        .entries
        .first()
        .map_or(Span::default(), |entry| entry.key.span);
    // `task` is the file's top level: `dt` and `derivatives` are written there.
    let section = if subject.section == "task" {
        None
    } else {
        match ast.get(subject.section) {
            Some(entry) => Some(entry),
            None => return Place::Task(task_span),
        }
    };
    let table = section.map_or(Some(ast), |entry| entry.value.node.as_table());
    let Some(key) = subject.key else {
        return match section {
            Some(entry) => Place::Written(entry_span(entry)),
            None => Place::Task(task_span),
        };
    };
    match table.and_then(|table| find(table, key)) {
        Some(entry) => Place::Written(entry_span(entry)),
        None => match section {
            Some(entry) => Place::Section(entry.key.span),
            None => Place::Task(task_span),
        },
    }
}

/// The entry `key` in `table` or in a table nested in it (`model { hsmm { d_max = .. } }`),
/// depth first in file order.
fn find<'a>(table: &'a Table, key: &str) -> Option<&'a Entry> {
    table.entries.iter().find_map(|entry| {
        if entry.key.node == key {
            return Some(entry);
        }
        match &entry.value.node {
            Value::Table(inner) => find(inner, key),
            _ => None,
        }
    })
}

/// The key and a value that fits on its line: a section is pointed at by its key alone.
fn entry_span(entry: &Entry) -> Span {
    match entry.value.node {
        Value::Table(_) => entry.key.span,
        _ => entry.key.span.cover(entry.value.span),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use taskc_lang::Syntax;
    use taskc_runtime::TrainError;

    const TASK: &str = "task t\ndt = 0.1 s\nmodel {\n  k = 3\n  hsmm { d_max = 20 steps }\n}\n";

    fn at(error: &dyn Coded) -> (String, Option<String>) {
        let ast = taskc_lang::parse(TASK, Syntax::Dsl).ast;
        let diagnostic = diagnostic(error, &ast);
        let span = diagnostic.primary_span();
        (TASK[span.start..span.end].to_string(), diagnostic.help)
    }

    #[test]
    fn a_written_key_is_pointed_at_even_when_nested() {
        let d_max = TrainError::DMax {
            d_max: 20,
            longest: 10,
            limit: 10,
        };
        assert_eq!(at(&d_max).0, "d_max = 20 steps");
        let few = TrainError::TooFewPoints { k: 3, points: 2 };
        assert_eq!(at(&few), ("k = 3".to_string(), None));
    }

    #[test]
    fn a_key_left_out_points_at_its_section_and_says_where_to_write_it() {
        let error = TrainError::NotPositiveDefinite {
            component: 1,
            frame: 1,
            cov_reg: 1e-5,
        };
        let (text, help) = at(&error);
        assert_eq!(text, "model");
        assert!(help.unwrap().contains("write `cov_reg` in `model`"));
    }

    #[test]
    fn a_section_left_out_points_at_the_task() {
        let error = taskc_runtime::skill::RunError::QpUnavailable;
        assert_eq!(at(&error).0, "task");
    }
}
