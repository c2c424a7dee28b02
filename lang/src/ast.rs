//! The one AST both surface syntaxes produce.
//!
//! A task file is a tree of tables. Each entry has a key and a value; named items such as
//! `frame valve_start { ... }` are entries of a table keyed by the item's kind
//! (`frame.valve_start`), exactly as TOML writes them. The front ends build a raw tree; the
//! [`schema`](crate::schema) pass checks it against the known keys and brings it to the
//! canonical form in which both syntaxes agree (entries in schema order, quantities parsed
//! out of TOML strings, names as names).
//!
//! Comments and blank lines are kept as trivia so that the formatter keeps them; equality
//! ignores trivia and spans.

use crate::span::Spanned;
use crate::units::Unit;

/// A table: the whole file, a section, or an inline `{ ... }` value.
#[derive(Clone, Debug, Default)]
pub struct Table {
    pub entries: Vec<Entry>,
    /// Comment lines after the last entry, before the closing brace or the end of the file,
    /// in the form of [`Trivia::comments`].
    pub trailing_comments: Vec<String>,
    /// Set when an entry of this table was dropped after an error, so that later phases do
    /// not add "missing key" errors on top of the one already reported.
    pub recovered: bool,
}

impl PartialEq for Table {
    fn eq(&self, other: &Table) -> bool {
        self.entries == other.entries
    }
}

impl Table {
    pub fn get(&self, key: &str) -> Option<&Entry> {
        self.entries.iter().find(|entry| entry.key.node == key)
    }

    /// The table under `key`, if there is one and it is a table.
    pub fn table(&self, key: &str) -> Option<&Table> {
        match &self.get(key)?.value.node {
            Value::Table(table) => Some(table),
            _ => None,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

#[derive(Clone, Debug)]
pub struct Entry {
    pub key: Spanned<String>,
    pub value: Spanned<Value>,
    pub trivia: Trivia,
}

impl PartialEq for Entry {
    fn eq(&self, other: &Entry) -> bool {
        self.key == other.key && self.value == other.value
    }
}

/// What surrounds an entry in the source but carries no meaning.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Trivia {
    /// The lines just above the entry: each a comment with its `#`, or an empty string for a
    /// blank line between comments (or between the last comment and the entry).
    pub comments: Vec<String>,
    /// Whether a blank line separated the entry from the one before.
    pub blank_before: bool,
    /// A comment at the end of the entry's line, with its `#`.
    pub trailing: Option<String>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// `0.1 s`, `7`, `-2.5e-3`.
    Number(Number),
    /// `[0.6, -0.2, 0] m`, `[1, 2, 3]`, `[x, y, z]`.
    List(List),
    /// `"../data/demo_*.csv"`.
    Str(String),
    /// A bare identifier or dotted path: an option (`kmeans`), a space (`R3`), a column
    /// (`position.x`) or a reference to a constant (`baxter.joint_min`).
    Name(String),
    Bool(bool),
    Table(Table),
    /// A value that was already reported as wrong; later phases skip it silently.
    Error,
}

impl Value {
    /// How the value is described in messages: "a number", "a string", ...
    pub fn describe(&self) -> &'static str {
        match self {
            Value::Number(Number { unit: None, .. }) => "a number",
            Value::Number(Number { unit: Some(_), .. }) => "a quantity",
            Value::List(_) => "a list",
            Value::Str(_) => "a string",
            Value::Name(_) => "a name",
            Value::Bool(_) => "a boolean",
            Value::Table(_) => "a table",
            Value::Error => "an invalid value",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Number {
    pub value: f64,
    pub unit: Option<Spanned<Unit>>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct List {
    pub items: Vec<Spanned<Value>>,
    /// A unit written after the closing bracket applies to every item.
    pub unit: Option<Spanned<Unit>>,
}

impl Value {
    pub fn as_table(&self) -> Option<&Table> {
        match self {
            Value::Table(table) => Some(table),
            _ => None,
        }
    }
}
