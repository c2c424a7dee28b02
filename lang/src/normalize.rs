//! Checks a raw tree against the [schema](crate::schema) and brings it to canonical form.
//!
//! Both front ends end here, so unknown keys, duplicates and value shapes are judged once,
//! the same way for `.task` and `.toml`. The output is the AST proper: entries in schema
//! order, quantities parsed out of TOML strings, options and spaces as names, column lists
//! as strings. A wrong value becomes [`Value::Error`] so that later phases skip it instead of
//! reporting it again.

use crate::ast::{Entry, List, Number, Table, Value};
use crate::dsl::lexer::{is_identifier, is_path};
use crate::dsl::parser::parse_value;
use crate::errors::{SyntaxError, suggest};
use crate::schema::{Field, ROOT, Shape};
use crate::span::{Span, Spanned};

/// Normalises the raw root table of a file whose text is `source`.
pub fn normalize(raw: Table, source: &str, errors: &mut Vec<SyntaxError>) -> Table {
    // When the top level could not be read whole (a bracket missing, a TOML error), an entry
    // may be missing from any table only because it was lost: mark them all recovered.
    let broken = raw.recovered;
    let mut normalizer = Normalizer {
        source,
        errors,
        broken,
    };
    normalizer.section(raw, ROOT, "at the top level")
}

/// The keys of a table seen so far, with where each was first written: a map, so that a
/// table of thousands of entries (`let` constants) is checked for duplicates in linear time.
#[derive(Default)]
struct Seen {
    keys: std::collections::HashMap<String, Span>,
}

impl Seen {
    /// Where the entry's key was first seen, or `None` (and it is remembered) if it is new.
    fn first(&mut self, entry: &Entry) -> Option<Span> {
        match self.keys.entry(entry.key.node.clone()) {
            std::collections::hash_map::Entry::Occupied(first) => Some(*first.get()),
            std::collections::hash_map::Entry::Vacant(slot) => {
                slot.insert(entry.key.span);
                None
            }
        }
    }
}

/// Whether a value is an empty table of named items (`frame`, `let`, `use`).
fn is_empty_group(shape: &Shape, value: &Value) -> bool {
    matches!(shape, Shape::Map { named: true, .. })
        && matches!(value, Value::Table(table) if table.entries.is_empty() && !table.recovered)
}

struct Normalizer<'a> {
    source: &'a str,
    errors: &'a mut Vec<SyntaxError>,
    broken: bool,
}

impl Normalizer<'_> {
    /// An empty table to fill from `raw`'s entries, keeping its trailing comments and
    /// whether an earlier error dropped entries from it.
    fn begin(&self, raw: Table) -> (Table, Vec<Entry>) {
        let table = Table {
            entries: Vec::with_capacity(raw.entries.len()),
            trailing_comments: raw.trailing_comments,
            recovered: raw.recovered || self.broken,
        };
        (table, raw.entries)
    }

    fn section(&mut self, raw: Table, fields: &'static [Field], within: &str) -> Table {
        let (mut table, entries) = self.begin(raw);
        let mut seen = Seen::default();
        for entry in entries {
            let Some(field) = fields.iter().find(|field| field.key == entry.key.node) else {
                let known: Vec<&'static str> = fields.iter().map(|field| field.key).collect();
                self.errors.push(SyntaxError::UnknownKey {
                    span: entry.key.span,
                    suggestion: suggest(&entry.key.node, known.iter().copied()),
                    key: entry.key.node,
                    within: within.to_string(),
                    known,
                });
                table.recovered = true;
                continue;
            };
            if self.is_duplicate(&mut seen, &entry) {
                table.recovered = true;
                continue;
            }
            let value = self.value(entry.value, &field.shape, &entry.key.node);
            // An empty group of named items (`[let]`, `use = {}` in TOML) says nothing, and
            // the DSL has no way to write one: it is dropped, so both syntaxes agree.
            if is_empty_group(&field.shape, &value.node) {
                table.trailing_comments.extend(entry.trivia.comments);
                continue;
            }
            table.entries.push(Entry { value, ..entry });
        }
        // The canonical order is the schema's; the sort is stable, so nothing else moves.
        table
            .entries
            .sort_by_key(|entry| fields.iter().position(|field| field.key == entry.key.node));
        table
    }

    fn map(&mut self, raw: Table, item: &'static Shape, what: &str) -> Table {
        let (mut table, entries) = self.begin(raw);
        let mut seen = Seen::default();
        for entry in entries {
            if !is_identifier(&entry.key.node) {
                self.errors.push(SyntaxError::InvalidName {
                    span: entry.key.span,
                    name: entry.key.node,
                });
                table.recovered = true;
                continue;
            }
            if self.is_duplicate(&mut seen, &entry) {
                table.recovered = true;
                continue;
            }
            let within = format!("in {what} `{}`", entry.key.node);
            let value = match item {
                Shape::Section(fields) => self.table(entry.value, &entry.key.node, |this, raw| {
                    this.section(raw, fields, &within)
                }),
                _ => self.value(entry.value, item, &entry.key.node),
            };
            table.entries.push(Entry { value, ..entry });
        }
        table
    }

    fn is_duplicate(&mut self, seen: &mut Seen, entry: &Entry) -> bool {
        let Some(first) = seen.first(entry) else {
            return false;
        };
        self.errors.push(SyntaxError::DuplicateKey {
            first,
            second: entry.key.span,
            key: entry.key.node.clone(),
        });
        true
    }

    fn value(&mut self, value: Spanned<Value>, shape: &'static Shape, key: &str) -> Spanned<Value> {
        if value.node == Value::Error {
            return value;
        }
        match shape {
            Shape::Quantity | Shape::Integer => self.quantity(value, shape, key),
            Shape::Integers => self.integers(value, key),
            Shape::Name | Shape::Space => self.name(value, shape, key),
            Shape::Choice(options) => self.choice(value, options, key),
            Shape::Str => match value.node {
                Value::Str(_) => value,
                _ => self.wrong(value, key, shape),
            },
            Shape::Bool => match value.node {
                Value::Bool(_) => value,
                _ => self.wrong(value, key, shape),
            },
            Shape::Names => self.names(value, key),
            Shape::Section(fields) => {
                let within = format!("in `{key}`");
                self.table(value, key, |this, raw| this.section(raw, fields, &within))
            }
            Shape::Map { item, what, .. } => {
                self.table(value, key, |this, raw| this.map(raw, item, what))
            }
            Shape::ValueOrMap {
                value: single,
                item,
                what,
            } => match value.node {
                Value::Table(_) => self.table(value, key, |this, raw| this.map(raw, item, what)),
                _ => self.value(value, single, key),
            },
        }
    }

    fn table(
        &mut self,
        value: Spanned<Value>,
        key: &str,
        inner: impl FnOnce(&mut Self, Table) -> Table,
    ) -> Spanned<Value> {
        match value.node {
            Value::Table(raw) => Spanned::new(Value::Table(inner(self, raw)), value.span),
            _ => {
                let found = value.node.describe();
                self.errors.push(SyntaxError::WrongType {
                    span: value.span,
                    key: key.to_string(),
                    expected: "a table `{ ... }`",
                    found,
                    hint: None,
                });
                Spanned::new(Value::Error, value.span)
            }
        }
    }

    fn wrong(&mut self, value: Spanned<Value>, key: &str, shape: &Shape) -> Spanned<Value> {
        let (expected, hint) = expectation(shape, &value.node);
        self.errors.push(SyntaxError::WrongType {
            span: value.span,
            key: key.to_string(),
            expected,
            found: value.node.describe(),
            hint,
        });
        Spanned::new(Value::Error, value.span)
    }

    fn quantity(&mut self, value: Spanned<Value>, shape: &Shape, key: &str) -> Spanned<Value> {
        match &value.node {
            Value::Number(_) | Value::Name(_) => value,
            Value::List(list) if is_plain_numbers(list) => value,
            Value::Str(text) => match self.parse_string(text, value.span) {
                Some(parsed) if !matches!(parsed.node, Value::Str(_)) => {
                    self.quantity(parsed, shape, key)
                }
                Some(_) => self.wrong(value, key, shape),
                None => Spanned::new(Value::Error, value.span),
            },
            _ => self.wrong(value, key, shape),
        }
    }

    fn integers(&mut self, value: Spanned<Value>, key: &str) -> Spanned<Value> {
        match &value.node {
            Value::List(list) if list.unit.is_none() && is_plain_numbers(list) => value,
            _ => self.wrong(value, key, &Shape::Integers),
        }
    }

    fn name(&mut self, value: Spanned<Value>, shape: &Shape, key: &str) -> Spanned<Value> {
        match value.node {
            Value::Name(name) if !name.contains('.') => Spanned::new(Value::Name(name), value.span),
            Value::Str(text) if is_identifier(&text) => Spanned::new(Value::Name(text), value.span),
            Value::Str(text) | Value::Name(text) => {
                self.errors.push(SyntaxError::InvalidName {
                    span: value.span,
                    name: text,
                });
                Spanned::new(Value::Error, value.span)
            }
            _ => self.wrong(value, key, shape),
        }
    }

    fn choice(
        &mut self,
        value: Spanned<Value>,
        options: &'static [&'static str],
        key: &str,
    ) -> Spanned<Value> {
        let written = match &value.node {
            Value::Name(name) | Value::Str(name) => name.clone(),
            _ => return self.wrong(value, key, &Shape::Choice(options)),
        };
        if options.contains(&written.as_str()) {
            return Spanned::new(Value::Name(written), value.span);
        }
        self.errors.push(SyntaxError::UnknownOption {
            span: value.span,
            key: key.to_string(),
            suggestion: suggest(&written, options.iter().copied()),
            written,
            options,
        });
        Spanned::new(Value::Error, value.span)
    }

    fn names(&mut self, value: Spanned<Value>, key: &str) -> Spanned<Value> {
        let Value::List(list) = value.node else {
            return self.wrong(value, key, &Shape::Names);
        };
        if list.unit.is_some() {
            return self.wrong(
                Spanned::new(Value::List(list), value.span),
                key,
                &Shape::Names,
            );
        }
        let mut items = Vec::with_capacity(list.items.len());
        for item in list.items {
            match item.node {
                // A column that can be written bare is a name in both syntaxes, others strings.
                Value::Name(name) | Value::Str(name) if is_path(&name) => {
                    items.push(Spanned::new(Value::Name(name), item.span))
                }
                Value::Name(name) | Value::Str(name) => {
                    items.push(Spanned::new(Value::Str(name), item.span))
                }
                Value::Error => items.push(item),
                _ => {
                    self.wrong(item, key, &Shape::Names);
                    return Spanned::new(Value::Error, value.span);
                }
            }
        }
        Spanned::new(Value::List(List { items, unit: None }), value.span)
    }

    /// Parses the text of a string value as a DSL value, with spans into this file. When the
    /// string was written with escapes, its inner offsets are unknown and every span is the
    /// whole string.
    fn parse_string(&mut self, text: &str, span: Span) -> Option<Spanned<Value>> {
        let inner_start = span.start + 1;
        let verbatim = span.len() >= 2
            && self.source.get(inner_start..span.end - 1) == Some(text)
            && matches!(self.source.as_bytes().get(span.start), Some(b'"' | b'\''));
        let relocate = |inner: Span| {
            if verbatim {
                inner.shifted(inner_start)
            } else {
                span
            }
        };
        match parse_value(text) {
            Ok(mut value) => {
                relocate_value(&mut value, &relocate);
                Some(value)
            }
            Err(errors) => {
                for error in errors {
                    self.errors.push(relocate_error(error, &relocate));
                }
                None
            }
        }
    }
}

fn is_plain_numbers(list: &List) -> bool {
    list.items.iter().all(|item| {
        matches!(
            item.node,
            Value::Number(Number { unit: None, .. }) | Value::Error
        )
    })
}

/// What a shape is called in "must be ..." messages, and a hint for a common slip.
fn expectation(shape: &Shape, found: &Value) -> (&'static str, Option<&'static str>) {
    match (shape, found) {
        (Shape::Quantity, Value::List(_)) => (
            "a number or a quantity",
            Some("write plain numbers in the list and one unit after the `]`: `[0.1, 0.2] m`"),
        ),
        (Shape::Quantity, _) => (
            "a number or a quantity",
            Some("write a number with its unit, e.g. `0.1 s`"),
        ),
        (Shape::Integer, _) => ("a whole number", None),
        (Shape::Integers, _) => (
            "a list of whole numbers",
            Some("write demonstration numbers like `[1, 2, 3]`"),
        ),
        (Shape::Name | Shape::Space, _) => ("a name", None),
        (Shape::Choice(_), _) => ("one of the options", None),
        (Shape::Str, Value::Name(_)) => ("a string", Some("put it in double quotes")),
        (Shape::Str, _) => ("a string", None),
        (Shape::Bool, _) => ("`true` or `false`", None),
        (Shape::Names, _) => (
            "a list of column names",
            Some("write the columns like `[x, y, z]`"),
        ),
        (Shape::Section(_) | Shape::Map { .. } | Shape::ValueOrMap { .. }, _) => {
            ("a table `{ ... }`", None)
        }
    }
}

fn relocate_value(value: &mut Spanned<Value>, relocate: &impl Fn(Span) -> Span) {
    value.span = relocate(value.span);
    match &mut value.node {
        Value::Number(number) => {
            if let Some(unit) = &mut number.unit {
                unit.span = relocate(unit.span);
            }
        }
        Value::List(list) => {
            if let Some(unit) = &mut list.unit {
                unit.span = relocate(unit.span);
            }
            for item in &mut list.items {
                relocate_value(item, relocate);
            }
        }
        Value::Table(table) => {
            for entry in &mut table.entries {
                entry.key.span = relocate(entry.key.span);
                relocate_value(&mut entry.value, relocate);
            }
        }
        Value::Str(_) | Value::Name(_) | Value::Bool(_) | Value::Error => {}
    }
}

fn relocate_error(error: SyntaxError, relocate: &impl Fn(Span) -> Span) -> SyntaxError {
    use SyntaxError as E;
    match error {
        E::UnexpectedCharacter { span, found } => E::UnexpectedCharacter {
            span: relocate(span),
            found,
        },
        E::UnterminatedString { span } => E::UnterminatedString {
            span: relocate(span),
        },
        E::InvalidEscape { span, escape } => E::InvalidEscape {
            span: relocate(span),
            escape,
        },
        E::InvalidNumber { span, text } => E::InvalidNumber {
            span: relocate(span),
            text,
        },
        E::UnknownUnit {
            span,
            written,
            suggestion,
        } => E::UnknownUnit {
            span: relocate(span),
            written,
            suggestion,
        },
        E::Expected {
            span,
            expected,
            found,
        } => E::Expected {
            span: relocate(span),
            expected,
            found,
        },
        E::Unclosed {
            open,
            delimiter,
            at_end,
        } => E::Unclosed {
            open: relocate(open),
            delimiter,
            at_end: relocate(at_end),
        },
        E::Unmatched { span, delimiter } => E::Unmatched {
            span: relocate(span),
            delimiter,
        },
        E::TooDeep { span } => E::TooDeep {
            span: relocate(span),
        },
        // The value parser makes none of the others; keep them as they are.
        other => other,
    }
}
