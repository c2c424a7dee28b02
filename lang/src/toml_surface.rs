//! The TOML surface: a `.toml` task file read with the `toml` crate into the same raw tree
//! the DSL parser builds, with a span for every key and value.
//!
//! TOML has no place for units, so a quantity with a unit is a string holding DSL value
//! text (`dt = "0.1 s"`); the schema pass parses it. Comments are not part of TOML's data
//! model, so they are recovered from the text, by the same rules as in the DSL:
//!
//! - comment lines just above a key or a `[header]` belong to that entry;
//! - a comment after a value or a header on its line is that entry's trailing comment;
//! - comment lines right after the last key of a `[header]` table (no blank line between)
//!   are the table's closing comments, as before the `}` of a DSL block;
//! - a comment inside a multi-line array goes above the array's entry, one inside a
//!   multi-line inline table closes that table;
//! - whatever is left ends the file.

use std::collections::BTreeMap;

use toml::Spanned as TomlSpanned;
use toml::de::{DeTable, DeValue};

use crate::ast::{Entry, List, Number, Table, Trivia, Value};
use crate::dsl::lexer::{BOM, is_blank, is_forbidden_in_comment};
use crate::errors::SyntaxError;
use crate::schema::{ROOT, Shape};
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
    let comments = scan_comments(source);
    errors.extend(comments.values().filter_map(Comment::forbidden_character));
    let mut reader = Reader {
        source,
        line_starts: line_starts(source),
        comments,
        errors: &mut errors,
    };
    let mut root = reader.table(document.into_inner(), None);
    root.trailing_comments = reader.leftover_comments();
    root.recovered |= !errors.is_empty();
    hoist_group_comments(&mut root);
    (root, errors)
}

/// A comment found in the text, with its `#` and without trailing blanks.
#[derive(Clone, Debug)]
struct Comment {
    offset: usize,
    text: String,
    /// Whether only blanks come before it on its line.
    own_line: bool,
}

impl Comment {
    /// TOML allows a few characters in comments that the DSL does not (C1 controls such as
    /// U+0085, and U+2028, U+2029); both syntaxes reject them alike so that a file converts
    /// to one the other front end accepts. Those below U+0080 the TOML parser reports.
    fn forbidden_character(&self) -> Option<SyntaxError> {
        let (index, found) = self
            .text
            .char_indices()
            .find(|&(_, c)| c as u32 >= 0x80 && is_forbidden_in_comment(c))?;
        let start = self.offset + index;
        Some(SyntaxError::UnexpectedCharacter {
            span: Span::new(start, start + found.len_utf8()),
            found,
        })
    }
}

/// Every comment of a TOML text by the offset of its `#`, skipping strings so that a `#`
/// in a string is not taken for one.
fn scan_comments(source: &str) -> BTreeMap<usize, Comment> {
    let bytes = source.as_bytes();
    let mut comments = BTreeMap::new();
    let mut at = if source.starts_with(BOM) {
        BOM.len_utf8()
    } else {
        0
    };
    let mut line_blank = true;
    while at < bytes.len() {
        match bytes[at] {
            b'#' => {
                let end = source[at..].find('\n').map_or(source.len(), |len| at + len);
                let text = source[at..end].trim_end_matches(is_blank).to_string();
                let own_line = line_blank;
                comments.insert(
                    at,
                    Comment {
                        offset: at,
                        text,
                        own_line,
                    },
                );
                at = end;
            }
            b'\n' => {
                line_blank = true;
                at += 1;
            }
            b' ' | b'\t' | b'\r' => at += 1,
            quote @ (b'"' | b'\'') => {
                line_blank = false;
                at = string_end(bytes, at, quote);
            }
            _ => {
                line_blank = false;
                at += 1;
            }
        }
    }
    comments
}

/// The offset after the string that opens at `start` with `quote`: basic or literal, on one
/// line or (tripled quotes) on many. An unclosed one-line string ends at its line's end.
fn string_end(bytes: &[u8], start: usize, quote: u8) -> usize {
    let escapes = quote == b'"';
    let triple = bytes[start..].starts_with(&[quote; 3]);
    let mut at = start + if triple { 3 } else { 1 };
    while at < bytes.len() {
        let byte = bytes[at];
        if escapes && byte == b'\\' {
            at += 2;
        } else if triple && bytes[at..].starts_with(&[quote; 3]) {
            // Up to two more quotes belong to the string's text: `""""a"""""`.
            let run = bytes[at..].iter().take_while(|&&b| b == quote).count();
            return at + run.min(5);
        } else if !triple && byte == quote {
            return at + 1;
        } else if !triple && byte == b'\n' {
            return at;
        } else {
            at += 1;
        }
    }
    bytes.len()
}

/// How a table value was written, which decides where its comments are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum TableForm {
    /// Under its own `[header]`.
    Header,
    /// `{ ... }`.
    Inline,
    /// Only implied by a dotted key or by a deeper header (`frame` in `[frame.a]`).
    Implied,
}

struct Reader<'a> {
    source: &'a str,
    line_starts: Vec<usize>,
    /// Comments not yet given to an entry, by offset.
    comments: BTreeMap<usize, Comment>,
    errors: &'a mut Vec<SyntaxError>,
}

type Item<'i> = (
    TomlSpanned<toml::de::DeString<'i>>,
    TomlSpanned<DeValue<'i>>,
);

impl Reader<'_> {
    /// The entries of a table; `header` is the span of its `[header]` when it has one.
    fn table(&mut self, table: DeTable<'_>, header: Option<Span>) -> Table {
        let mut items: Vec<Option<Item<'_>>> = table.into_iter().map(Some).collect();
        let mut entries: Vec<Option<Entry>> = vec![None; items.len()];
        // The table's own lines first: the comments right after them close it, and a deeper
        // header further down must not take them.
        let late: Vec<bool> = items
            .iter()
            .map(|item| {
                item.as_ref()
                    .is_some_and(|(_, value)| self.holds_header(value))
            })
            .collect();
        self.read_items(&mut items, &mut entries, |index| !late[index]);
        let trailing_comments = match header {
            Some(header) => self.closing_comments(&entries, header),
            None => Vec::new(),
        };
        self.read_items(&mut items, &mut entries, |index| late[index]);
        Table {
            entries: entries.into_iter().flatten().collect(),
            trailing_comments,
            ..Table::default()
        }
    }

    /// Reads the items that `chosen` picks, each into its place in `entries`.
    fn read_items(
        &mut self,
        items: &mut [Option<Item<'_>>],
        entries: &mut [Option<Entry>],
        chosen: impl Fn(usize) -> bool,
    ) {
        for index in (0..items.len()).filter(|&index| chosen(index)) {
            if let Some((key, value)) = items[index].take() {
                entries[index] = Some(self.entry(key, value));
            }
        }
    }

    /// The comment lines right after a header table's last line of its own.
    fn closing_comments(&mut self, entries: &[Option<Entry>], header: Span) -> Vec<String> {
        let last_line = entries
            .iter()
            .flatten()
            .map(|entry| self.line_of(entry.value.span.end.saturating_sub(1)))
            .chain(std::iter::once(self.line_of(header.start)))
            .max()
            .unwrap_or(0);
        self.comment_lines_after(last_line)
    }

    fn entry(
        &mut self,
        key: TomlSpanned<toml::de::DeString<'_>>,
        value: TomlSpanned<DeValue<'_>>,
    ) -> Entry {
        let key_span = Span::from(key.span());
        let key = Spanned::new(key.into_inner().into_owned(), key_span);
        let value_span = Span::from(value.span());
        let form = self.table_form(value_span);
        // Children first: a header `[frame.a]` puts `frame` and `a` on one line, and the
        // comments above it belong to the innermost entry.
        let mut value = self.value(value.into_inner(), value_span);
        let mut trivia = self.trivia(key_span, &value, form);
        let inside = self.comments_within(value_span, &value, form);
        match &mut value.node {
            Value::Table(table) => table.trailing_comments.extend(inside),
            _ => trivia.comments.extend(inside),
        }
        Entry { key, value, trivia }
    }

    fn table_form(&self, span: Span) -> TableForm {
        match self.source.as_bytes().get(span.start) {
            Some(b'[') => TableForm::Header,
            Some(b'{') => TableForm::Inline,
            _ => TableForm::Implied,
        }
    }

    /// Whether a value is a table written under a header, or holds one.
    fn holds_header(&self, value: &TomlSpanned<DeValue<'_>>) -> bool {
        let DeValue::Table(table) = value.get_ref() else {
            return false;
        };
        match self.table_form(Span::from(value.span())) {
            TableForm::Header => true,
            TableForm::Inline => false,
            TableForm::Implied => table.values().any(|inner| self.holds_header(inner)),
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
            DeValue::Table(table) => {
                let header = (self.table_form(span) == TableForm::Header).then_some(span);
                Value::Table(self.table(table, header))
            }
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

    fn line_range(&self, line: usize) -> std::ops::Range<usize> {
        let start = self.line_starts[line];
        let end = self
            .line_starts
            .get(line + 1)
            .copied()
            .unwrap_or(self.source.len());
        start..end
    }

    fn is_blank_line(&self, line: usize) -> bool {
        let text = &self.source[self.line_range(line)];
        text.trim_start_matches(BOM).trim().is_empty()
    }

    /// Takes the comment that is alone on `line`, if there is one.
    fn take_comment_line(&mut self, line: usize) -> Option<String> {
        let (&offset, comment) = self.comments.range(self.line_range(line)).next()?;
        if !comment.own_line {
            return None;
        }
        self.comments.remove(&offset).map(|comment| comment.text)
    }

    /// The comment lines that directly follow `line`, up to the first other line.
    fn comment_lines_after(&mut self, line: usize) -> Vec<String> {
        let mut comments = Vec::new();
        let mut next = line + 1;
        while next < self.line_starts.len() {
            let Some(text) = self.take_comment_line(next) else {
                break;
            };
            comments.push(text);
            next += 1;
        }
        comments
    }

    fn trivia(&mut self, key_span: Span, value: &Spanned<Value>, form: TableForm) -> Trivia {
        // Walk up over comment lines and the blank lines between them.
        let mut comments = Vec::new();
        let mut line = self.line_of(key_span.start);
        let mut blanks = 0;
        while line > 0 {
            if let Some(text) = self.take_comment_line(line - 1) {
                comments.extend(std::iter::repeat_n(String::new(), blanks.min(1)));
                comments.push(text);
                blanks = 0;
            } else if self.is_blank_line(line - 1) {
                blanks += 1;
            } else {
                break;
            }
            line -= 1;
        }
        comments.reverse();
        let is_table = matches!(value.node, Value::Table(_));
        // A header always has a blank line above it, so the line says nothing.
        let blank_before = blanks > 0 && !(is_table && form == TableForm::Header);
        let trailing = match value.node {
            Value::Table(_) if form == TableForm::Implied => None,
            _ => self.comment_after(value.span.end),
        };
        Trivia {
            comments,
            blank_before,
            trailing,
        }
    }

    /// The comment on the rest of the line after `offset`, if only a separating comma comes
    /// before it.
    fn comment_after(&mut self, offset: usize) -> Option<String> {
        let rest = self.source.get(offset..)?;
        let skipped = rest.len() - rest.trim_start_matches([' ', '\t']).len();
        let rest = &rest[skipped..];
        let comma = usize::from(rest.starts_with(','));
        let rest = &rest[comma..];
        let at =
            offset + skipped + comma + (rest.len() - rest.trim_start_matches([' ', '\t']).len());
        self.comments.remove(&at).map(|comment| comment.text)
    }

    /// The comments no entry took, which end the file, with a blank line where the text had
    /// lines between them.
    fn leftover_comments(&mut self) -> Vec<String> {
        let mut comments = Vec::new();
        let mut previous_line = None;
        for comment in std::mem::take(&mut self.comments).into_values() {
            let line = self.line_of(comment.offset);
            if previous_line.is_some_and(|previous| line > previous + 1) {
                comments.push(String::new());
            }
            comments.push(comment.text);
            previous_line = Some(line);
        }
        comments
    }

    /// Comments inside a multi-line array or inline table that no entry took.
    fn comments_within(
        &mut self,
        span: Span,
        value: &Spanned<Value>,
        form: TableForm,
    ) -> Vec<String> {
        let nested = match value.node {
            Value::List(_) => true,
            Value::Table(_) => form == TableForm::Inline,
            _ => false,
        };
        if !nested || span.is_empty() {
            return Vec::new();
        }
        let offsets: Vec<usize> = self
            .comments
            .range(span.start..span.end)
            .map(|(&at, _)| at)
            .collect();
        offsets
            .into_iter()
            .filter_map(|at| self.comments.remove(&at))
            .map(|comment| comment.text)
            .collect()
    }
}

/// A named group such as `frame` or `let` has no line of its own in the DSL: the comments
/// written at its `[frame]` or `[let]` header go above its first item, or to the end of the
/// file when it has none.
fn hoist_group_comments(root: &mut Table) {
    let mut orphans = Vec::new();
    for entry in &mut root.entries {
        let named = ROOT.iter().any(|field| {
            field.key == entry.key.node && matches!(field.shape, Shape::Map { named: true, .. })
        });
        let Value::Table(group) = &mut entry.value.node else {
            continue;
        };
        if !named {
            continue;
        }
        let mut comments = std::mem::take(&mut entry.trivia.comments);
        comments.extend(entry.trivia.trailing.take());
        comments.append(&mut group.trailing_comments);
        match group.entries.first_mut() {
            Some(first) => {
                comments.append(&mut first.trivia.comments);
                first.trivia.comments = comments;
                first.trivia.blank_before |= std::mem::take(&mut entry.trivia.blank_before);
            }
            None => orphans.extend(comments.into_iter().filter(|c| !c.is_empty())),
        }
    }
    orphans.append(&mut root.trailing_comments);
    root.trailing_comments = orphans;
}

fn line_starts(source: &str) -> Vec<usize> {
    std::iter::once(0)
        .chain(source.match_indices('\n').map(|(index, _)| index + 1))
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
    fn comments_at_headers_inside_values_and_closing_tables() {
        let source = "[model] # the model\nk = 7\ntrain = [\n  1, # first\n  # more\n  2,\n]\n# seed = 1\n\n# next\n[controller]\nr = { a = 1, # the a\n}\n\n# end\n";
        let (table, errors) = parse(source);
        assert!(errors.is_empty(), "{errors:?}");
        let model = table.get("model").unwrap();
        assert_eq!(model.trivia.trailing.as_deref(), Some("# the model"));
        let inner = table.table("model").unwrap();
        assert_eq!(
            inner.get("train").unwrap().trivia.comments,
            ["# first", "# more"]
        );
        assert_eq!(inner.trailing_comments, ["# seed = 1"]);
        let controller = table.get("controller").unwrap();
        assert_eq!(controller.trivia.comments, ["# next"]);
        let r = table.table("controller").unwrap().table("r").unwrap();
        assert_eq!(
            r.get("a").unwrap().trivia.trailing.as_deref(),
            Some("# the a")
        );
        assert_eq!(table.trailing_comments, ["# end"]);
    }

    #[test]
    fn a_hash_in_a_string_is_not_a_comment() {
        let (table, errors) = parse("a = \"x # y\" # z\nb = \"\"\"\n# not\n\"\"\"\n");
        assert!(errors.is_empty(), "{errors:?}");
        assert_eq!(
            table.get("a").unwrap().trivia.trailing.as_deref(),
            Some("# z")
        );
        assert!(table.get("b").unwrap().trivia.comments.is_empty());
        assert!(table.trailing_comments.is_empty());
    }

    #[test]
    fn byte_order_mark_and_line_separators_follow_the_dsl_rules() {
        let (table, errors) = parse("\u{FEFF}# top\na = 1\n");
        assert!(errors.is_empty(), "{errors:?}");
        assert_eq!(table.get("a").unwrap().trivia.comments, ["# top"]);
        for separator in ['\u{85}', '\u{2028}', '\u{2029}'] {
            let (_, errors) = parse(&format!("a = 1 # x{separator}\n"));
            assert!(
                errors.iter().any(|error| matches!(
                    error,
                    SyntaxError::UnexpectedCharacter { found, .. } if *found == separator
                )),
                "{separator:?}: {errors:?}"
            );
        }
    }

    #[test]
    fn comments_of_a_named_group_header_go_to_its_first_item() {
        let (table, errors) = parse("# the constants\n[let] # all\nx = \"1 m\"\n");
        assert!(errors.is_empty(), "{errors:?}");
        let x = table.table("let").unwrap().get("x").unwrap();
        assert_eq!(x.trivia.comments, ["# the constants", "# all"]);
    }

    #[test]
    fn reports_toml_errors_with_a_span_and_recovers() {
        let (table, errors) = parse("dt = = 1\nk = 7\n");
        assert!(!errors.is_empty());
        assert!(matches!(errors[0], SyntaxError::Toml { .. }));
        assert!(table.get("k").is_some());
    }
}
