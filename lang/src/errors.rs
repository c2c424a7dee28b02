//! Every syntax error the language reports, with all of its user-facing text in one place.
//!
//! Each variant notes an input that triggers it. The codes are stable: scripts and editors
//! match on them, and docs/errors.md documents each one.

use crate::diagnostic::Diagnostic;
use crate::span::Span;

/// Codes of this crate, in order. `docs/errors.md` has an entry for each.
pub const CODES: &[&str] = &[
    "E0001", "E0002", "E0003", "E0004", "E0005", "E0006", "E0007", "E0008", "E0009", "E0010",
    "E0011", "E0012", "E0013", "E0014", "E0015",
];

#[derive(Clone, Debug)]
pub enum SyntaxError {
    /// `dt = 0.1 s $`
    UnexpectedCharacter { span: Span, found: char },
    /// `files = "demo_*.csv`
    UnterminatedString { span: Span },
    /// `files = "demo\q.csv"`
    InvalidEscape { span: Span, escape: char },
    /// `alpha = 1.2.3`
    InvalidNumber { span: Span, text: String },
    /// `dt = 10 parsec`
    UnknownUnit {
        span: Span,
        written: String,
        suggestion: Option<String>,
    },
    /// `model k 3`
    Expected {
        span: Span,
        expected: String,
        found: String,
    },
    /// `model {` with no `}` before the end of the file.
    Unclosed {
        open: Span,
        delimiter: char,
        at_end: Span,
    },
    /// A `}` with no `{` to close.
    Unmatched { span: Span, delimiter: char },
    /// `dt = = 3` in a `.toml` file.
    Toml { span: Span, message: String },
    /// `modle { k = 7 }`
    UnknownKey {
        span: Span,
        key: String,
        within: String,
        suggestion: Option<String>,
        known: Vec<&'static str>,
    },
    /// `k = 7` written twice in one table.
    DuplicateKey {
        first: Span,
        second: Span,
        key: String,
    },
    /// `k = "seven"`
    WrongType {
        span: Span,
        key: String,
        expected: &'static str,
        found: &'static str,
        hint: Option<&'static str>,
    },
    /// `init = kmean`
    UnknownOption {
        span: Span,
        key: String,
        written: String,
        options: &'static [&'static str],
        suggestion: Option<String>,
    },
    /// `[frame."valve start"]` in a `.toml` file.
    InvalidName { span: Span, name: String },
    /// `x = [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]`
    TooDeep { span: Span },
}

impl SyntaxError {
    pub fn into_diagnostic(self) -> Diagnostic {
        match self {
            SyntaxError::UnexpectedCharacter { span, found } => Diagnostic::error(
                "E0001",
                format!("I did not expect the character `{}` here", shown(found)),
            )
            .with_label(span, "unexpected character")
            .with_help("remove it; comments start with `#`"),
            SyntaxError::UnterminatedString { span } => {
                Diagnostic::error("E0002", "this string is never closed")
                    .with_label(span, "the string starts here")
                    .with_help("close it with `\"` on the same line")
            }
            SyntaxError::InvalidEscape { span, escape } => Diagnostic::error(
                "E0003",
                format!("`\\{}` is not an escape I know", escape.escape_debug()),
            )
            .with_label(span, "unknown escape")
            .with_help("the escapes are `\\\"`, `\\\\`, `\\n` and `\\t`; write `/` in paths"),
            SyntaxError::InvalidNumber { span, text } => {
                Diagnostic::error("E0004", format!("`{text}` is not a number I can read"))
                    .with_label(span, "not a finite number")
                    .with_help("write numbers like `7`, `-0.5` or `2e-3`")
            }
            SyntaxError::UnknownUnit {
                span,
                written,
                suggestion,
            } => {
                let help = match suggestion {
                    Some(unit) => format!("did you mean `{unit}`?"),
                    None => "units are s, ms, min, steps, m, cm, mm, rad, deg, and m/s, \
                             rad/s, deg/s, m/s^2, ... for rates"
                        .to_string(),
                };
                Diagnostic::error("E0005", format!("`{written}` is not a unit I know"))
                    .with_label(span, "unknown unit")
                    .with_help(help)
            }
            SyntaxError::Expected {
                span,
                expected,
                found,
            } => Diagnostic::error(
                "E0006",
                format!("I was expecting {expected}, found {found}"),
            )
            .with_label(span, format!("expected {expected}"))
            .with_help("each line is `key = value`, `section { ... }` or `kind name { ... }`"),
            SyntaxError::Unclosed {
                open,
                delimiter,
                at_end,
            } => {
                let close = if delimiter == '{' { '}' } else { ']' };
                Diagnostic::error("E0007", format!("this `{delimiter}` is never closed"))
                    .with_label(open, "opened here")
                    .with_label(at_end, format!("expected `{close}` before this"))
                    .with_help(format!("add the missing `{close}`"))
            }
            SyntaxError::Unmatched { span, delimiter } => {
                Diagnostic::error("E0008", format!("this `{delimiter}` closes nothing"))
                    .with_label(span, "no matching opening bracket")
                    .with_help("remove it, or add the opening bracket it belongs to")
            }
            SyntaxError::Toml { span, message } => {
                Diagnostic::error("E0009", format!("this is not valid TOML: {message}"))
                    .with_label(span, "here")
                    .with_help(
                        "see https://toml.io for the syntax, or write the task as a `.task` file",
                    )
            }
            SyntaxError::UnknownKey {
                span,
                key,
                within,
                suggestion,
                known,
            } => {
                let help = match suggestion {
                    Some(suggestion) => format!("did you mean `{suggestion}`?"),
                    None => format!("the keys here are {}", quote_list(&known)),
                };
                Diagnostic::error("E0010", format!("`{key}` is not a key I know {within}"))
                    .with_label(span, "unknown key")
                    .with_help(help)
            }
            SyntaxError::DuplicateKey { first, second, key } => {
                Diagnostic::error("E0011", format!("`{key}` is given twice"))
                    .with_label(second, "given again here")
                    .with_label(first, "first given here")
                    .with_help("keep one of the two")
            }
            SyntaxError::WrongType {
                span,
                key,
                expected,
                found,
                hint,
            } => {
                let diagnostic = Diagnostic::error(
                    "E0012",
                    format!("`{key}` must be {expected}, but this is {found}"),
                )
                .with_label(span, format!("expected {expected}"));
                match hint {
                    Some(hint) => diagnostic.with_help(hint),
                    None => diagnostic,
                }
            }
            SyntaxError::UnknownOption {
                span,
                key,
                written,
                options,
                suggestion,
            } => {
                let help = match suggestion {
                    Some(option) => format!("did you mean `{option}`?"),
                    None => format!("choose one of {}", quote_list(options)),
                };
                Diagnostic::error("E0013", format!("`{written}` is not an option for `{key}`"))
                    .with_label(span, format!("the options are {}", quote_list(options)))
                    .with_help(help)
            }
            SyntaxError::InvalidName { span, name } => {
                Diagnostic::error("E0014", format!("`{name}` cannot be used as a name"))
                    .with_label(span, "not an identifier")
                    .with_help(
                        "names start with a letter or `_` and contain letters, digits and `_`",
                    )
            }
            SyntaxError::TooDeep { span } => {
                Diagnostic::error("E0015", "this value is nested too deeply")
                    .with_label(span, "nesting goes deeper than 16 levels here")
                    .with_help("task files need at most a few levels of `[` and `{`")
            }
        }
    }
}

/// A character as a message shows it: itself, or its escape when it cannot be seen.
fn shown(c: char) -> String {
    if c.is_control() || c.is_whitespace() {
        c.escape_default().to_string()
    } else {
        c.to_string()
    }
}

/// "`a`, `b` or `c`".
/// At most [`QUOTED_AT_MOST`] items are listed, then how many more there are, so that a
/// file with thousands of names does not make a message of thousands of words.
pub fn quote_list(items: &[&str]) -> String {
    if items.len() > QUOTED_AT_MOST {
        let shown: Vec<String> = items[..QUOTED_AT_MOST - 1]
            .iter()
            .map(|item| format!("`{item}`"))
            .collect();
        let more = items.len() - shown.len();
        return format!("{} and {more} more", shown.join(", "));
    }
    let quoted: Vec<String> = items.iter().map(|item| format!("`{item}`")).collect();
    match quoted.split_last() {
        None => "none".to_string(),
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
    }
}

/// The most items [`quote_list`] names.
pub const QUOTED_AT_MOST: usize = 12;

/// The closest candidate to a misspelt word, if one is close enough to be worth saying.
///
/// A candidate that differs only in case always wins; otherwise the Jaro-Winkler
/// similarity must be at least 0.8, which catches transpositions and dropped letters
/// (`modle`, `alph`) without suggesting unrelated words.
pub fn suggest<'a>(written: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<String> {
    let mut best: Option<(f64, &str)> = None;
    for candidate in candidates {
        if candidate.eq_ignore_ascii_case(written) {
            return Some(candidate.to_string());
        }
        let score = strsim::jaro_winkler(
            &written.to_ascii_lowercase(),
            &candidate.to_ascii_lowercase(),
        );
        if score >= 0.8 && best.is_none_or(|(best_score, _)| score > best_score) {
            best = Some((score, candidate));
        }
    }
    best.map(|(_, candidate)| candidate.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggests_close_words_only() {
        assert_eq!(
            suggest("modle", ["model", "demos", "frame"]).as_deref(),
            Some("model")
        );
        assert_eq!(suggest("K", ["k", "alpha"]).as_deref(), Some("k"));
        assert_eq!(suggest("alph", ["k", "alpha"]).as_deref(), Some("alpha"));
        assert_eq!(suggest("zzz", ["k", "alpha"]), None);
    }

    #[test]
    fn quote_list_reads_as_english() {
        assert_eq!(quote_list(&["a"]), "`a`");
        assert_eq!(quote_list(&["a", "b", "c"]), "`a`, `b` or `c`");
        let many: Vec<String> = (0..100).map(|i| format!("n{i}")).collect();
        let many: Vec<&str> = many.iter().map(String::as_str).collect();
        let text = quote_list(&many);
        assert!(text.ends_with("`n10` and 89 more"), "{text}");
    }

    #[test]
    fn codes_are_unique_and_ordered() {
        let mut sorted = CODES.to_vec();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted, CODES);
    }
}
