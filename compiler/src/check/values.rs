//! Reading values of the AST as quantities of a physical kind, counts and names, with the
//! diagnostics for wrong units, ranges and lengths.

use std::rc::Rc;

use taskc_lang::{Entry, Span, Spanned, Value};

use crate::check::scope::{Lookup, Quantity, Scope};
use crate::errors::SemanticError;
use crate::source::{FileDiagnostic, FileId};
use crate::units::{Kind, kind, si_factor};

/// The unit a quantity must have.
#[derive(Clone, Copy, Debug)]
pub enum Dim {
    /// A plain number: weights, ratios, quaternion coefficients.
    Plain,
    /// A unit of this kind is required.
    Of(Kind),
    /// A plain number (taken as SI) or a unit of one of these kinds.
    PlainOr(&'static [Kind]),
    /// A count of steps, or a time that the task's `dt` turns into steps.
    Duration { dt: f64 },
}

/// How many values a quantity must have.
#[derive(Clone, Copy, Debug)]
pub enum Len {
    One,
    /// Exactly this many, as a list.
    Exactly(usize),
    /// One value for every coordinate, or a single value for all of them.
    EachOrAll(usize),
}

/// Reads the AST of one file, reporting into a shared list.
pub struct Checker<'a> {
    pub file: FileId,
    pub scope: &'a Scope,
    pub diagnostics: &'a mut Vec<FileDiagnostic>,
}

/// Diagnostics after which an unknown name gets no did-you-mean: more than are shown.
const SUGGESTIONS_UNTIL: usize = 2 * crate::MAX_DIAGNOSTICS_PER_FILE;

impl Checker<'_> {
    pub fn report(&mut self, error: SemanticError) {
        self.diagnostics.push(FileDiagnostic {
            file: self.file,
            diagnostic: error.into_diagnostic(),
        });
    }

    /// The quantity a value stands for, following a reference to a constant. `None` when the
    /// value is not a quantity, or was already reported as wrong.
    pub fn resolve(&mut self, value: &Spanned<Value>) -> Option<Quantity> {
        match &value.node {
            Value::Number(number) => Some(Quantity {
                values: Rc::from([number.value]),
                is_list: false,
                unit: number.unit.as_ref().map(|unit| unit.node),
                span: value.span,
                unit_span: number.unit.as_ref().map(|unit| unit.span),
            }),
            Value::List(list) => {
                let mut values = Vec::with_capacity(list.items.len());
                for item in &list.items {
                    match item.node {
                        Value::Number(ref number) => values.push(number.value),
                        // An item already reported by the parser.
                        _ => return None,
                    }
                }
                Some(Quantity {
                    values: values.into(),
                    is_list: true,
                    unit: list.unit.as_ref().map(|unit| unit.node),
                    span: value.span,
                    unit_span: list.unit.as_ref().map(|unit| unit.span),
                })
            }
            Value::Name(path) => self.reference(path, value.span),
            _ => None,
        }
    }

    fn reference(&mut self, path: &str, span: Span) -> Option<Quantity> {
        match self.scope.lookup(path) {
            Lookup::Found(quantity) => Some(Quantity {
                span,
                unit_span: None,
                ..quantity.clone()
            }),
            Lookup::NoNamespace { namespace } => {
                let known: Vec<String> = self
                    .scope
                    .namespaces
                    .iter()
                    .map(|(name, _)| name.clone())
                    .collect();
                let suggestion =
                    taskc_lang::errors::suggest(namespace, known.iter().map(String::as_str));
                let name = namespace.to_string();
                self.report(SemanticError::UnknownName {
                    span,
                    what: "namespace",
                    name,
                    suggestion,
                    known,
                });
                None
            }
            Lookup::NoConstant { namespace } => {
                // Past the diagnostics anyone will read, looking for a suggestion among every
                // visible name would make a file of many wrong names quadratic to check.
                let known = if self.diagnostics.len() < SUGGESTIONS_UNTIL {
                    self.scope.candidates(namespace)
                } else {
                    Vec::new()
                };
                let suggestion =
                    taskc_lang::errors::suggest(path, known.iter().map(String::as_str));
                let name = path.to_string();
                self.report(SemanticError::UnknownName {
                    span,
                    what: "constant",
                    name,
                    suggestion,
                    known,
                });
                None
            }
        }
    }

    /// Converts a resolved quantity to SI (or steps), checking its unit against `dim`.
    pub fn convert(&mut self, quantity: &Quantity, key: &str, dim: Dim) -> Option<Vec<f64>> {
        let span = quantity.unit_span.unwrap_or(quantity.span);
        let found = quantity.unit.map(kind);
        let factor = quantity.unit.map_or(1.0, si_factor);
        let scale = match (dim, found) {
            (Dim::Plain, None) => 1.0,
            (Dim::Plain, Some(found)) => {
                self.report(SemanticError::WrongKind {
                    span,
                    key: key.to_string(),
                    expected: "a plain number".to_string(),
                    found: found.describe(),
                    help: "remove the unit".to_string(),
                });
                return None;
            }
            (Dim::Of(expected), None) => {
                self.missing_unit(quantity.span, key, expected.describe(), expected.examples());
                return None;
            }
            (Dim::Of(expected), Some(found)) if found == expected => factor,
            (Dim::Of(expected), Some(found)) => {
                let help = format!("write it in {}", expected.examples());
                self.wrong_kind(span, key, expected.describe().to_string(), found, help);
                return None;
            }
            (Dim::PlainOr(_), None) => 1.0,
            (Dim::PlainOr(kinds), Some(found)) if kinds.contains(&found) => factor,
            (Dim::PlainOr(kinds), Some(found)) => {
                let expected = kinds
                    .iter()
                    .map(|kind| kind.describe())
                    .collect::<Vec<_>>()
                    .join(" or ");
                let examples = kinds
                    .iter()
                    .map(|kind| kind.examples())
                    .collect::<Vec<_>>()
                    .join("; or ");
                let help = format!("write a plain number (read in SI units) or use {examples}");
                self.wrong_kind(
                    span,
                    key,
                    format!("a plain number or {expected}"),
                    found,
                    help,
                );
                return None;
            }
            (Dim::Duration { .. }, None) => {
                self.missing_unit(quantity.span, key, "a duration", "`steps`, or s, ms or min");
                return None;
            }
            (Dim::Duration { .. }, Some(Kind::Steps)) => 1.0,
            (Dim::Duration { dt }, Some(Kind::Time)) => factor / dt,
            (Dim::Duration { .. }, Some(found)) => {
                let help = "write it in `steps`, or in s, ms or min".to_string();
                self.wrong_kind(
                    span,
                    key,
                    "a number of steps or a time".to_string(),
                    found,
                    help,
                );
                return None;
            }
        };
        Some(quantity.values.iter().map(|value| value * scale).collect())
    }

    fn missing_unit(&mut self, span: Span, key: &str, expected: &str, examples: &str) {
        self.report(SemanticError::MissingUnit {
            span,
            key: key.to_string(),
            expected: expected.to_string(),
            examples: examples.to_string(),
        });
    }

    fn wrong_kind(&mut self, span: Span, key: &str, expected: String, found: Kind, help: String) {
        self.report(SemanticError::WrongKind {
            span,
            key: key.to_string(),
            expected,
            found: found.describe(),
            help,
        });
    }

    /// Reads `entry` as a quantity of `len` values, converted to SI.
    pub fn values(&mut self, entry: &Entry, dim: Dim, len: Len) -> Option<Vec<f64>> {
        let key = entry.key.node.as_str();
        let quantity = self.resolve(&entry.value)?;
        let count = quantity.values.len();
        let length_ok = match len {
            Len::One => !quantity.is_list,
            Len::Exactly(n) => quantity.is_list && count == n,
            Len::EachOrAll(n) => !quantity.is_list || count == n,
        };
        if !length_ok {
            let expected = match len {
                Len::One => "a single value".to_string(),
                Len::Exactly(n) => format!("a list of {n} values"),
                Len::EachOrAll(n) => format!("one value, or a list of {n} (one per coordinate)"),
            };
            let found = if quantity.is_list {
                format!("a list of {count}")
            } else {
                "a single value".to_string()
            };
            self.report(SemanticError::WrongLength {
                span: quantity.span,
                key: key.to_string(),
                expected,
                found,
            });
            return None;
        }
        let mut values = self.convert(&quantity, key, dim)?;
        if let Len::EachOrAll(n) = len
            && !quantity.is_list
        {
            values = vec![values[0]; n];
        }
        Some(values)
    }

    /// Reads `entry` as one number in SI.
    pub fn scalar(&mut self, entry: &Entry, dim: Dim) -> Option<f64> {
        self.values(entry, dim, Len::One).map(|values| values[0])
    }

    /// Reads `entry` as a fixed-size vector in SI.
    pub fn vector<const N: usize>(&mut self, entry: &Entry, dim: Dim) -> Option<[f64; N]> {
        let values = self.values(entry, dim, Len::Exactly(N))?;
        values.try_into().ok()
    }

    /// Reports `value` out of range unless `ok`; returns `ok`.
    pub fn require(
        &mut self,
        ok: bool,
        entry: &Entry,
        value: f64,
        range: &str,
        help: Option<String>,
    ) -> bool {
        if !ok {
            self.report(SemanticError::OutOfRange {
                span: entry.value.span,
                key: entry.key.node.clone(),
                value: taskc_lang::format::float_text(value),
                range: range.to_string(),
                help,
            });
        }
        ok
    }

    /// A scalar that must lie in `[low, high]`.
    pub fn scalar_in(&mut self, entry: &Entry, dim: Dim, low: f64, high: f64) -> Option<f64> {
        let value = self.scalar(entry, dim)?;
        let range = match (low, high) {
            (low, f64::INFINITY) => format!("at least {}", taskc_lang::format::float_text(low)),
            (low, high) => format!("between {} and {}", float(low), float(high)),
        };
        self.require(value >= low && value <= high, entry, value, &range, None)
            .then_some(value)
    }

    /// A scalar that must be above zero.
    pub fn positive(&mut self, entry: &Entry, dim: Dim) -> Option<f64> {
        let value = self.scalar(entry, dim)?;
        self.require(value > 0.0, entry, value, "above 0", None)
            .then_some(value)
    }

    /// A whole number that must be plain or a duration, in `[low, high]`.
    pub fn count(&mut self, entry: &Entry, dim: Dim, low: u64, high: u64) -> Option<u64> {
        let value = self.scalar(entry, dim)?;
        let rounded = value.round();
        // Durations converted from time may carry rounding error in the last bits.
        if (value - rounded).abs() > 1e-9 * value.abs().max(1.0) {
            let (shown, help) = match dim {
                Dim::Duration { dt } => (
                    format!("{} steps", float(value)),
                    format!(
                        "write a whole number of `steps`, or a multiple of `dt` ({} s)",
                        float(dt)
                    ),
                ),
                _ => (float(value), "round it to a whole number".to_string()),
            };
            self.report(SemanticError::NotInteger {
                span: entry.value.span,
                key: entry.key.node.clone(),
                value: shown,
                help,
            });
            return None;
        }
        let range = if high == u64::MAX {
            format!("at least {low}")
        } else {
            format!("between {low} and {high}")
        };
        let help =
            (rounded > high as f64).then(|| format!("{high} is the most taskc accepts here"));
        let ok = rounded >= low as f64 && rounded <= high as f64;
        self.require(ok, entry, value, &range, help)
            .then_some(rounded as u64)
    }

    /// The name a value holds, if it is a name.
    pub fn name<'v>(&self, entry: &'v Entry) -> Option<&'v str> {
        match &entry.value.node {
            Value::Name(name) => Some(name),
            _ => None,
        }
    }

    pub fn string<'v>(&self, entry: &'v Entry) -> Option<&'v str> {
        match &entry.value.node {
            Value::Str(text) => Some(text),
            _ => None,
        }
    }

    pub fn boolean(&self, entry: &Entry) -> Option<bool> {
        match entry.value.node {
            Value::Bool(flag) => Some(flag),
            _ => None,
        }
    }
}

fn float(value: f64) -> String {
    taskc_lang::format::float_text(value)
}

impl Checker<'_> {
    /// Reads the optional `key` of `table` with `read`; a value that is present but wrong
    /// clears `ok`.
    pub fn optional<T>(
        &mut self,
        table: Option<&taskc_lang::Table>,
        key: &str,
        ok: &mut bool,
        read: impl FnOnce(&mut Self, &Entry) -> Option<T>,
    ) -> Option<T> {
        let entry = table?.get(key)?;
        if entry.value.node == Value::Error {
            *ok = false;
            return None;
        }
        let value = read(self, entry);
        *ok &= value.is_some();
        value
    }
}
