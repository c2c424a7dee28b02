//! Diagnostics: plain data built by every checking phase, rendered with miette.
//!
//! A diagnostic knows spans but not files; the caller that knows which file it belongs to
//! pairs the two when rendering. Syntax diagnostics are made in this crate, semantic ones
//! in `taskc-compiler`, and both use this one type.

use std::fmt;

use miette::{GraphicalReportHandler, GraphicalTheme, LabeledSpan, SourceSpan};

use crate::excerpt::Excerpt;
use crate::span::Span;

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    Warning,
    Error,
}

/// A span with the words drawn under it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Label {
    pub span: Span,
    pub message: String,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    /// Stable code such as `E0010`, documented in docs/errors.md.
    pub code: &'static str,
    pub severity: Severity,
    pub message: String,
    /// The first label is the primary one: it gives the line and column that editors show.
    pub labels: Vec<Label>,
    pub help: Option<String>,
}

impl Diagnostic {
    pub fn error(code: &'static str, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            code,
            severity: Severity::Error,
            message: message.into(),
            labels: Vec::new(),
            help: None,
        }
    }

    pub fn with_label(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.labels.push(Label {
            span,
            message: message.into(),
        });
        self
    }

    pub fn with_help(mut self, help: impl Into<String>) -> Diagnostic {
        self.help = Some(help.into());
        self
    }

    /// The span editors jump to: the first label's, or the start of the file.
    pub fn primary_span(&self) -> Span {
        self.labels
            .first()
            .map_or(Span::default(), |label| label.span)
    }

    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

/// How a diagnostic is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RenderStyle {
    /// Unicode box drawing without colour: stable text for snapshots and pipes.
    Plain,
    /// With ANSI colours, for a terminal.
    Colour,
}

/// Renders one diagnostic against the file it belongs to, in miette's graphical style.
/// Only an excerpt of the file is shown (see [`crate::excerpt`]): the lines around the
/// labels, each cut to a window, so that no file makes a diagnostic long.
pub fn render(
    diagnostic: &Diagnostic,
    file_name: &str,
    source: &str,
    style: RenderStyle,
) -> String {
    let theme = match style {
        RenderStyle::Plain => GraphicalTheme::unicode_nocolor(),
        RenderStyle::Colour => GraphicalTheme::unicode(),
    };
    let handler = GraphicalReportHandler::new_themed(theme)
        .with_width(100)
        .with_links(false);
    let spans: Vec<Span> = diagnostic.labels.iter().map(|label| label.span).collect();
    let report = Report {
        diagnostic,
        excerpt: Excerpt::new(file_name, source, &spans),
        source_text: source,
    };
    let mut out = String::new();
    // Writing into a String cannot fail; an error here would be a bug in miette.
    if handler.render_report(&mut out, &report).is_err() {
        out = format!("{}: {}\n", diagnostic.code, diagnostic.message);
    }
    out
}

/// The adapter that shows one of our diagnostics to miette.
struct Report<'a> {
    diagnostic: &'a Diagnostic,
    excerpt: Excerpt,
    source_text: &'a str,
}

impl Report<'_> {
    /// A label's span in the excerpt; a stale or synthetic span is clamped into the file.
    fn place(&self, span: Span) -> SourceSpan {
        self.excerpt.map_span(self.source_text, span)
    }
}

impl fmt::Debug for Report<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.diagnostic.fmt(f)
    }
}

impl fmt::Display for Report<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.diagnostic.message)
    }
}

impl std::error::Error for Report<'_> {}

impl miette::Diagnostic for Report<'_> {
    fn code<'b>(&'b self) -> Option<Box<dyn fmt::Display + 'b>> {
        Some(Box::new(self.diagnostic.code))
    }

    fn severity(&self) -> Option<miette::Severity> {
        Some(match self.diagnostic.severity {
            Severity::Error => miette::Severity::Error,
            Severity::Warning => miette::Severity::Warning,
        })
    }

    fn help<'b>(&'b self) -> Option<Box<dyn fmt::Display + 'b>> {
        self.diagnostic
            .help
            .as_ref()
            .map(|help| Box::new(help) as Box<dyn fmt::Display>)
    }

    fn source_code(&self) -> Option<&dyn miette::SourceCode> {
        Some(&self.excerpt)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        let labels = self
            .diagnostic
            .labels
            .iter()
            .enumerate()
            .map(|(index, label)| {
                let text = (!label.message.is_empty()).then(|| label.message.clone());
                if index == 0 {
                    LabeledSpan::new_primary_with_span(text, self.place(label.span))
                } else {
                    LabeledSpan::new_with_span(text, self.place(label.span))
                }
            });
        Some(Box::new(labels))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_code_message_label_and_help_without_colour() {
        let source = "dt = 10 m\n";
        let diagnostic = Diagnostic::error("E0102", "`dt` must be a time")
            .with_label(Span::new(5, 9), "this is a length")
            .with_help("write it in s or ms, e.g. `dt = 10 ms`");
        let text = render(&diagnostic, "valve.task", source, RenderStyle::Plain);
        assert!(text.contains("E0102"), "{text}");
        assert!(text.contains("valve.task:1:6"), "{text}");
        assert!(text.contains("this is a length"), "{text}");
        assert!(text.contains("help: write it in s or ms"), "{text}");
        assert!(
            !text.contains('\u{1b}'),
            "no escape codes in plain style: {text:?}"
        );
    }

    #[test]
    fn a_span_past_the_end_is_clamped() {
        let diagnostic =
            Diagnostic::error("E0005", "cut short").with_label(Span::new(50, 90), "here");
        let text = render(&diagnostic, "x.task", "abc", RenderStyle::Plain);
        assert!(text.contains("cut short"));
    }

    #[test]
    fn a_label_far_along_a_long_line_shows_a_window_with_the_true_column() {
        let source = format!("{}$\n", " ".repeat(65_536));
        let diagnostic =
            Diagnostic::error("E0001", "unexpected").with_label(Span::new(65_536, 65_537), "here");
        let text = render(&diagnostic, "x.task", &source, RenderStyle::Plain);
        assert!(text.contains("x.task:1:65537"), "{text}");
        assert!(text.contains("…"), "the cut is marked: {text}");
        assert!(text.len() < 1_000, "{} bytes", text.len());
    }

    #[test]
    fn far_apart_labels_show_their_own_lines_only() {
        let mut source = String::from("a = 1\n");
        source.push_str(&"# filler\n".repeat(10_000));
        source.push_str("a = 2\n");
        let second = source.rfind("a = 2").unwrap();
        let diagnostic = Diagnostic::error("E0011", "twice")
            .with_label(Span::new(second, second + 1), "again")
            .with_label(Span::new(0, 1), "first");
        let text = render(&diagnostic, "x.task", &source, RenderStyle::Plain);
        assert!(text.contains("10002"), "the true line number: {text}");
        assert!(text.len() < 2_000, "{} bytes: {text}", text.len());
    }

    #[test]
    fn a_label_over_many_lines_is_shown_by_its_first() {
        let source = format!("model {{\n{}}}\n", "  k = 1\n".repeat(1_000));
        let diagnostic =
            Diagnostic::error("E0101", "missing").with_label(Span::new(0, source.len()), "here");
        let text = render(&diagnostic, "x.task", &source, RenderStyle::Plain);
        assert!(text.len() < 1_000, "{} bytes: {text}", text.len());
    }
}
