//! Task files of taskc: the `.task` DSL and the TOML form, read into one AST with byte
//! spans, with syntax diagnostics and a canonical formatter.
//!
//! This crate knows how task files are written, not what they mean: units are symbols here,
//! and nothing is computed. Parsing never fails; it returns the tree it could build and
//! every problem it found.
//!
//! ```
//! use taskc_lang::{Syntax, parse};
//! let parsed = parse("task demo\ndt = 0.1 s\n", Syntax::Dsl);
//! assert!(parsed.diagnostics.is_empty());
//! assert!(parsed.ast.get("dt").is_some());
//! ```

#![forbid(unsafe_code)]

pub mod ast;
pub mod diagnostic;
pub mod dsl;
pub mod errors;
pub mod excerpt;
pub mod format;
pub mod json_schema;
pub mod normalize;
pub mod schema;
pub mod span;
pub mod toml_surface;
pub mod units;

use std::path::Path;

pub use ast::{Entry, List, Number, Table, Trivia, Value};
pub use diagnostic::{Diagnostic, Label, RenderStyle, Severity, render};
pub use span::{Span, Spanned, line_col};
pub use units::Unit;

/// The two ways to write a task file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Syntax {
    /// The `.task` DSL.
    Dsl,
    /// The `.toml` form.
    Toml,
}

impl Syntax {
    /// The syntax a path's extension names: `.task` or `.toml`.
    pub fn from_path(path: &Path) -> Option<Syntax> {
        match path.extension()?.to_str()? {
            "task" => Some(Syntax::Dsl),
            "toml" => Some(Syntax::Toml),
            _ => None,
        }
    }

    pub fn extension(self) -> &'static str {
        match self {
            Syntax::Dsl => "task",
            Syntax::Toml => "toml",
        }
    }
}

/// A parsed file: the AST and every syntax diagnostic, in source order.
#[derive(Clone, Debug)]
pub struct Parsed {
    pub ast: Table,
    pub diagnostics: Vec<Diagnostic>,
}

impl Parsed {
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}

/// Parses a task file written in `syntax`.
pub fn parse(source: &str, syntax: Syntax) -> Parsed {
    let (raw, mut errors) = match syntax {
        Syntax::Dsl => dsl::parser::parse(source),
        Syntax::Toml => toml_surface::parse(source),
    };
    let ast = normalize::normalize(raw, source, &mut errors);
    let mut diagnostics: Vec<Diagnostic> = errors
        .into_iter()
        .map(errors::SyntaxError::into_diagnostic)
        .collect();
    diagnostics.sort_by_key(|diagnostic| diagnostic.primary_span().start);
    Parsed { ast, diagnostics }
}

/// Prints an AST in `syntax`, canonically.
pub fn format(ast: &Table, syntax: Syntax) -> String {
    match syntax {
        Syntax::Dsl => format::to_dsl(ast),
        Syntax::Toml => format::to_toml(ast),
    }
}

pub use json_schema::json_schema;
