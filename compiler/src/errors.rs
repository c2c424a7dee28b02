//! Every semantic error the compiler reports, with all of its user-facing text in one place.
//!
//! Each variant notes an input that triggers it. Codes are stable and documented in
//! docs/errors.md.

use taskc_lang::Diagnostic;
use taskc_lang::Span;
use taskc_lang::errors::quote_list;

/// Codes of this crate, in order.
pub const CODES: &[&str] = &[
    "E0101", "E0102", "E0103", "E0104", "E0105", "E0106", "E0107", "E0108", "E0109", "E0110",
    "E0111", "E0112", "E0113", "E0114", "E0115", "E0116", "E0117",
];

#[derive(Clone, Debug)]
pub enum SemanticError {
    /// A task file without `dt`.
    Missing {
        span: Span,
        what: String,
        within: String,
        example: &'static str,
    },
    /// `dt = 10 m`
    WrongKind {
        span: Span,
        key: String,
        expected: String,
        found: &'static str,
        help: String,
    },
    /// `dt = 0.1`
    MissingUnit {
        span: Span,
        key: String,
        expected: String,
        examples: String,
    },
    /// `alpha = 1.5`
    OutOfRange {
        span: Span,
        key: String,
        value: String,
        range: String,
        help: Option<String>,
    },
    /// `k = 7.5`
    NotInteger {
        span: Span,
        key: String,
        value: String,
        help: String,
    },
    /// `position = [1, 2] m` for an R3 block.
    WrongLength {
        span: Span,
        key: String,
        expected: String,
        found: String,
    },
    /// `limits { positon = ... }` or `max = baxter.jont_max`
    UnknownName {
        span: Span,
        what: &'static str,
        name: String,
        suggestion: Option<String>,
        known: Vec<String>,
    },
    /// A frame named like a state block.
    Clash {
        first: Span,
        second: Span,
        name: String,
        first_what: &'static str,
        second_what: &'static str,
    },
    /// `orientation = SO3`
    UnknownSpace {
        span: Span,
        written: String,
        suggestion: Option<String>,
    },
    /// `quat` and `rpy` in one frame.
    Conflict {
        first: Span,
        second: Span,
        first_key: String,
        second_key: String,
    },
    /// `min = 1 m, max = 0.5 m`
    EmptyRange {
        min: Span,
        max: Span,
        key: String,
        coordinate: Option<usize>,
        low: String,
        high: String,
    },
    /// `train = [1, 2]`, `test = [2, 3]`
    ListedTwice {
        first: Span,
        second: Span,
        index: u64,
        first_list: &'static str,
        second_list: &'static str,
    },
    /// `quat = [1, 1, 0, 0]`
    NotUnit {
        span: Span,
        norm: f64,
        normalised: String,
    },
    /// `use "missing.task" as lib`
    Unreadable {
        span: Span,
        path: String,
        reason: String,
    },
    /// `let a = b` and `let b = a`, or two files that use each other.
    Cycle {
        span: Span,
        what: String,
        help: &'static str,
    },
    /// `limits { position = { max = 1 m } }` with `rate_limits { position = { max = 1 rad/s } }`
    MixedFamilies {
        first: Span,
        second: Span,
        block: String,
        first_family: &'static str,
        second_family: &'static str,
    },
    /// `position = [0, 0, 0] m` in a frame with `from = columns`.
    DoesNotApply {
        span: Span,
        key: String,
        because: String,
        help: String,
    },
}

impl SemanticError {
    pub fn into_diagnostic(self) -> Diagnostic {
        match self {
            SemanticError::Missing {
                span,
                what,
                within,
                example,
            } => Diagnostic::error("E0101", format!("{within} needs {what}"))
                .with_label(span, format!("{what} is missing here"))
                .with_help(format!("add it, for example `{example}`")),
            SemanticError::WrongKind {
                span,
                key,
                expected,
                found,
                help,
            } => Diagnostic::error(
                "E0102",
                format!("`{key}` must be {expected}, but this is {found}"),
            )
            .with_label(span, format!("this is {found}"))
            .with_help(help),
            SemanticError::MissingUnit {
                span,
                key,
                expected,
                examples,
            } => Diagnostic::error(
                "E0103",
                format!("`{key}` is {expected}, and this number has no unit"),
            )
            .with_label(span, "which unit?")
            .with_help(format!("add its unit: {examples}")),
            SemanticError::OutOfRange {
                span,
                key,
                value,
                range,
                help,
            } => {
                let diagnostic = Diagnostic::error(
                    "E0104",
                    format!("`{key}` is {value}, but it must be {range}"),
                )
                .with_label(span, format!("must be {range}"));
                match help {
                    Some(help) => diagnostic.with_help(help),
                    None => diagnostic,
                }
            }
            SemanticError::NotInteger {
                span,
                key,
                value,
                help,
            } => Diagnostic::error(
                "E0105",
                format!("`{key}` must be a whole number, but it is {value}"),
            )
            .with_label(span, "not a whole number")
            .with_help(help),
            SemanticError::WrongLength {
                span,
                key,
                expected,
                found,
            } => Diagnostic::error(
                "E0106",
                format!("`{key}` needs {expected}, but this is {found}"),
            )
            .with_label(span, found)
            .with_help(format!("give {expected}")),
            SemanticError::UnknownName {
                span,
                what,
                name,
                suggestion,
                known,
            } => {
                let help = match (suggestion, known.is_empty()) {
                    (Some(suggestion), _) => format!("did you mean `{suggestion}`?"),
                    (None, true) => format!("no {what} is declared"),
                    (None, false) => {
                        let known: Vec<&str> = known.iter().map(String::as_str).collect();
                        format!("the {what}s are {}", quote_list(&known))
                    }
                };
                Diagnostic::error("E0107", format!("there is no {what} `{name}`"))
                    .with_label(span, format!("unknown {what}"))
                    .with_help(help)
            }
            SemanticError::Clash {
                first,
                second,
                name,
                first_what,
                second_what,
            } => Diagnostic::error(
                "E0108",
                format!("`{name}` names both a {first_what} and a {second_what}"),
            )
            .with_label(second, format!("the {second_what}"))
            .with_label(first, format!("the {first_what}"))
            .with_help("rename one of them: their demonstration columns would be confused"),
            SemanticError::UnknownSpace {
                span,
                written,
                suggestion,
            } => {
                let help = match suggestion {
                    Some(space) => format!("did you mean `{space}`?"),
                    None => "a block is `R1`, `R2`, `R3`, ... (Euclidean) or `quat` (unit quaternion w, x, y, z)".to_string(),
                };
                Diagnostic::error("E0109", format!("`{written}` is not a space I know"))
                    .with_label(span, "unknown space")
                    .with_help(help)
            }
            SemanticError::Conflict {
                first,
                second,
                first_key,
                second_key,
            } => Diagnostic::error(
                "E0110",
                format!("`{first_key}` and `{second_key}` cannot be given together"),
            )
            .with_label(second, format!("`{second_key}` given here"))
            .with_label(first, format!("`{first_key}` given here"))
            .with_help("keep one of the two"),
            SemanticError::EmptyRange {
                min,
                max,
                key,
                coordinate,
                low,
                high,
            } => {
                let which = match coordinate {
                    Some(index) => format!(" for coordinate {}", index + 1),
                    None => String::new(),
                };
                Diagnostic::error(
                    "E0111",
                    format!("the limits of `{key}` leave no room{which}: min {low} is not below max {high}"),
                )
                .with_label(min, "min")
                .with_label(max, "max")
                .with_help("make min smaller than max, or swap them")
            }
            SemanticError::ListedTwice {
                first,
                second,
                index,
                first_list,
                second_list,
            } => {
                let message = if first_list == second_list {
                    format!("demonstration {index} is listed twice in `{first_list}`")
                } else {
                    format!("demonstration {index} is in both `{first_list}` and `{second_list}`")
                };
                Diagnostic::error("E0112", message)
                    .with_label(second, format!("in `{second_list}`"))
                    .with_label(first, format!("in `{first_list}`"))
                    .with_help("a demonstration is used for training or for testing, once")
            }
            SemanticError::NotUnit {
                span,
                norm,
                normalised,
            } => Diagnostic::error(
                "E0113",
                format!("this quaternion has norm {norm:.6}, not 1"),
            )
            .with_label(span, "not a unit quaternion")
            .with_help(format!("normalise it: `{normalised}`")),
            SemanticError::Unreadable { span, path, reason } => {
                Diagnostic::error("E0114", format!("I cannot read `{path}`: {reason}"))
                    .with_label(span, "used here")
                    .with_help("paths are relative to the file that uses them")
            }
            SemanticError::Cycle { span, what, help } => {
                Diagnostic::error("E0115", format!("{what} depends on itself"))
                    .with_label(span, "this leads back here")
                    .with_help(help)
            }
            SemanticError::MixedFamilies {
                first,
                second,
                block,
                first_family,
                second_family,
            } => Diagnostic::error(
                "E0116",
                format!(
                    "the limits of block `{block}` mix {first_family} and {second_family} units"
                ),
            )
            .with_label(second, second_family)
            .with_label(first, first_family)
            .with_help("a block is measured in metres or in radians, not both"),
            SemanticError::DoesNotApply {
                span,
                key,
                because,
                help,
            } => Diagnostic::error("E0117", format!("`{key}` does not apply here: {because}"))
                .with_label(span, "has no effect")
                .with_help(help),
        }
    }
}
