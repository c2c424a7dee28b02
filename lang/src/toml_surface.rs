//! The TOML surface: a `.toml` task file read with the `toml` crate into the same raw tree
//! the DSL parser builds, with a span for every key and value.
//!
//! TOML has no place for units, so a quantity with a unit is a string holding DSL value
//! text (`dt = "0.1 s"`); the schema pass parses it. Comments are not part of TOML's data
//! model, so they are recovered from the text: full-line comments go to the key below them,
//! a comment after a value on its line goes to that value's entry.

use std::collections::BTreeMap;

use toml::Spanned as TomlSpanned;
use toml::de::{DeTable, DeValue};

use crate::ast::{Entry, List, Number, Table, Trivia, Value};
use crate::errors::SyntaxError;
use crate::span::{Span, Spanned};

/// Reads a `.toml` task file into a raw tree.
pub fn parse(source: &str) -> (Table, Vec<SyntaxError>) {
    let (document, toml_errors) = DeTable::parse_recoverable(source);
    let mut errors: Vec<SyntaxError> = toml_errors
        .into_iter()
        .map(|error| {
            let span = error.span().map_or(Span::default(), Span::from);
            SyntaxError::Toml {
                span,
                message: error.message().trim().to_string(),
            }
        })
        .collect();
    let mut reader = Reader {
        source,
        line_starts: line_starts(source),
        comments: full_line_comments(source),
        errors: &mut errors,
    };
    let mut root = reader.table(document.into_inner());
    root.trailing_comments = reader.comments.values().cloned().collect();
    root.recovered |= !errors.is_empty();
    (root, errors)
}

struct Reader<'a> {
    source: &'a str,
    line_starts: Vec<usize>,
    /// Full-line comments not yet given to an entry, by line index.
    comments: BTreeMap<usize, String>,
    errors: &'a mut Vec<SyntaxError>,
}

impl Reader<'_> {
    fn table(&mut self, table: DeTable<'_>) -> Table {
        let mut entries = Vec::with_capacity(table.len());
        for (key, value) in table {
            let key_span = Span::from(key.span());
            let key = Spanned::new(key.into_inner().into_owned(), key_span);
            let value_span = Span::from(value.span());
            // Children first: a header `[frame.a]` puts `frame` and `a` on one line, and the
            // comments above it belong to the innermost entry.
            let value = self.value(value.into_inner(), value_span);
            let trivia = self.trivia(key_span, &value);
            entries.push(Entry { key, value, trivia });
        }
        Table {
            entries,
            ..Table::default()
        }
    }

    fn value(&mut self, value: DeValue<'_>, span: Span) -> Spanned<Value> {
        // After a syntax error the TOML parser fills in values that were never written,
        // with an empty span; they must not be checked as if the user wrote them.
        if span.is_empty() && !matches!(value, DeValue::Table(_)) {
            return Spanned::new(Value::Error, span);
        }
        let node = match value {
            DeValue::String(text) => Value::Str(text.into_owned()),
            DeValue::Integer(integer) => {
                match i64::from_str_radix(integer.as_str(), integer.radix()) {
                    // Counts in task files are far below 2^53, where every integer is exact.
                    Ok(number) => Value::Number(Number {
                        value: number as f64,
                        unit: None,
                    }),
                    Err(_) => self.invalid_number(integer.to_string(), span),
                }
            }
            DeValue::Float(float) => match float.as_str().parse::<f64>() {
                Ok(number) if number.is_finite() => Value::Number(Number {
                    value: number,
                    unit: None,
                }),
                _ => self.invalid_number(float.to_string(), span),
            },
            DeValue::Boolean(flag) => Value::Bool(flag),
            DeValue::Datetime(_) => {
                self.errors.push(SyntaxError::Toml {
                    span,
                    message: "dates and times have no meaning in a task file".to_string(),
                });
                Value::Error
            }
            DeValue::Array(array) => {
                let items = array
                    .into_iter()
                    .map(|item: TomlSpanned<DeValue<'_>>| {
                        let item_span = Span::from(item.span());
                        self.value(item.into_inner(), item_span)
                    })
                    .collect();
                Value::List(List { items, unit: None })
            }
            DeValue::Table(table) => Value::Table(self.table(table)),
        };
        Spanned::new(node, span)
    }

    fn invalid_number(&mut self, text: String, span: Span) -> Value {
        self.errors.push(SyntaxError::InvalidNumber { span, text });
        Value::Error
    }

    fn line_of(&self, offset: usize) -> usize {
        self.line_starts
            .partition_point(|&start| start <= offset)
            .saturating_sub(1)
    }

    fn trivia(&mut self, key_span: Span, value: &Spanned<Value>) -> Trivia {
        // Walk up over comment lines and the blank lines between them.
        let mut comments = Vec::new();
        let mut line = self.line_of(key_span.start);
        let mut blanks = 0;
        while line > 0 {
            if let Some(text) = self.comments.remove(&(line - 1)) {
                comments.extend(std::iter::repeat_n(String::new(), blanks.min(1)));
                comments.push(text);
                blanks = 0;
            } else if self.line_text(line - 1).trim().is_empty() {
                blanks += 1;
            } else {
                break;
            }
            line -= 1;
        }
        comments.reverse();
        let blank_before = blanks > 0;
        // A table under a `[header]` has no line of its own to end; an inline one does.
        let inline = self.source.as_bytes().get(value.span.start) == Some(&b'{');
        let trailing = match value.node {
            Value::Table(_) if !inline => None,
            _ => self.comment_after(value.span.end),
        };
        Trivia {
            comments,
            blank_before,
            trailing,
        }
    }

    fn line_text(&self, line: usize) -> &str {
        let start = self.line_starts[line];
        let end = self
            .line_starts
            .get(line + 1)
            .copied()
            .unwrap_or(self.source.len());
        &self.source[start..end]
    }

    /// The comment on the rest of the line after `offset`, if nothing else is there.
    fn comment_after(&self, offset: usize) -> Option<String> {
        let rest = self.source.get(offset..)?;
        let line = rest.split('\n').next().unwrap_or("").trim();
        line.starts_with('#').then(|| line.to_string())
    }
}

fn line_starts(source: &str) -> Vec<usize> {
    std::iter::once(0)
        .chain(source.match_indices('\n').map(|(index, _)| index + 1))
        .collect()
}

/// Lines whose first non-blank character is `#`, from the `#` on.
fn full_line_comments(source: &str) -> BTreeMap<usize, String> {
    source
        .split('\n')
        .enumerate()
        .filter_map(|(line, text)| {
            let text = text.trim();
            text.starts_with('#').then(|| (line, text.to_string()))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_tables_in_order_with_spans() {
        let source = "task = \"valve\"\ndt = \"0.1 s\"\n\n[frame.b]\nfrom = \"columns\"\n\n[frame.a]\nfrom = \"identity\"\n";
        let (table, errors) = parse(source);
        assert!(errors.is_empty(), "{errors:?}");
        let keys: Vec<&str> = table.entries.iter().map(|e| e.key.node.as_str()).collect();
        assert_eq!(keys, ["task", "dt", "frame"]);
        let frames = table.table("frame").unwrap();
        let names: Vec<&str> = frames.entries.iter().map(|e| e.key.node.as_str()).collect();
        assert_eq!(names, ["b", "a"], "source order is kept");
        let dt = table.get("dt").unwrap();
        assert_eq!(&source[dt.value.span.range()], "\"0.1 s\"");
    }

    #[test]
    fn keeps_comments() {
        let source = "#:schema ../docs/task.schema.json\n\n# the name\ntask = \"v\" # name\n\n# the step\ndt = \"1 s\"\n# end\n";
        let (table, _) = parse(source);
        let task = table.get("task").unwrap();
        assert_eq!(
            task.trivia.comments,
            ["#:schema ../docs/task.schema.json", "", "# the name"]
        );
        assert_eq!(task.trivia.trailing.as_deref(), Some("# name"));
        let dt = table.get("dt").unwrap();
        assert_eq!(dt.trivia.comments, ["# the step"]);
        assert!(dt.trivia.blank_before);
        assert_eq!(table.trailing_comments, ["# end"]);
    }

    #[test]
    fn reports_toml_errors_with_a_span_and_recovers() {
        let (table, errors) = parse("dt = = 1\nk = 7\n");
        assert!(!errors.is_empty());
        assert!(matches!(errors[0], SyntaxError::Toml { .. }));
        assert!(table.get("k").is_some());
    }
}
