//! The part of a file a diagnostic shows: the lines around its labels, each cut to a
//! window around the label, handed to miette in place of the whole file.
//!
//! miette draws every line between the first and the last label and whole lines however
//! long, and its layout code panics on a label past column 65,535. A diagnostic therefore
//! shows at most a few lines per label, each at most [`LINE_WINDOW`] characters, so that
//! the echoed source stays within a few kilobytes whatever the file holds. Lines keep
//! their true numbers and the header its true line and column.

use std::ops::Range;

use miette::{MietteError, MietteSpanContents, SourceCode, SourceSpan, SpanContents};

use crate::span::{Span, floor_char_boundary};

/// The most characters of one line shown; longer lines are cut around the label.
pub const LINE_WINDOW: usize = 120;
/// How many characters of a cut line are shown before the label's start.
const LEAD: usize = 30;
/// A label over more lines than this is shown on its first line only.
const MAX_LABEL_LINES: usize = 8;
/// Lines above and below each label, as miette draws them.
const CONTEXT_LINES: usize = 1;
/// Groups of lines at most this many lines apart are shown as one, as miette would.
const MERGE_GAP: usize = 10;
/// The mark of a cut.
const CUT: &str = "…";

/// One line of the excerpt: where its shown part is in the file and in the excerpt.
#[derive(Debug)]
struct ShownLine {
    /// The shown bytes of the original line.
    original: Range<usize>,
    /// The start and the end (before its line break) of the original line.
    line_start: usize,
    line_end: usize,
    /// Where the shown bytes start in the excerpt, after the cut mark if any.
    at: usize,
    /// Whether the end of the line was cut (a mark follows the shown bytes).
    cut_end: bool,
}

/// A run of consecutive original lines.
#[derive(Debug)]
struct Group {
    /// 0-based number of the first line in the file.
    first_line: usize,
    /// Its bytes in the excerpt, line breaks between lines included.
    range: Range<usize>,
    lines: Vec<ShownLine>,
}

/// The excerpt of a file for one diagnostic.
#[derive(Debug)]
pub struct Excerpt {
    name: String,
    text: String,
    groups: Vec<Group>,
}

impl Excerpt {
    /// The excerpt of `source` that shows `spans` (already clamped into the file).
    pub fn new(name: &str, source: &str, spans: &[Span]) -> Excerpt {
        let mut ranges: Vec<(usize, usize)> = spans
            .iter()
            .map(|span| {
                let (first, last) = line_range(source, shown_span(source, *span));
                (first.saturating_sub(CONTEXT_LINES), last + CONTEXT_LINES)
            })
            .collect();
        ranges.sort_unstable();
        let mut merged: Vec<(usize, usize)> = Vec::new();
        for (first, last) in ranges {
            match merged.last_mut() {
                Some(previous) if first <= previous.1 + MERGE_GAP + 1 => {
                    previous.1 = previous.1.max(last)
                }
                _ => merged.push((first, last)),
            }
        }
        let mut excerpt = Excerpt {
            name: name.to_string(),
            text: String::new(),
            groups: Vec::new(),
        };
        let mut lines = LineCursor::new(source);
        for (first, last) in merged {
            excerpt.push_group(source, &mut lines, first, last, spans);
        }
        excerpt
    }

    fn push_group(
        &mut self,
        source: &str,
        lines: &mut LineCursor<'_>,
        first: usize,
        last: usize,
        spans: &[Span],
    ) {
        if !self.text.is_empty() {
            self.text.push('\n');
        }
        let start = self.text.len();
        let mut group = Group {
            first_line: first,
            range: start..start,
            lines: Vec::new(),
        };
        for number in first..=last {
            let Some(line) = lines.line(number) else {
                break;
            };
            if number > first {
                self.text.push('\n');
            }
            let window = window(source, line.clone(), spans);
            let cut_start = window.start > line.start;
            let cut_end = window.end < line.end;
            if cut_start {
                self.text.push_str(CUT);
            }
            let at = self.text.len();
            self.text.push_str(&source[window.clone()]);
            if cut_end {
                self.text.push_str(CUT);
            }
            group.lines.push(ShownLine {
                original: window,
                line_start: line.start,
                line_end: line.end,
                at,
                cut_end,
            });
        }
        if group.lines.is_empty() {
            // A line past the last one: nothing to show, but offsets still map.
            group.lines.push(ShownLine {
                original: source.len()..source.len(),
                line_start: source.len(),
                line_end: source.len(),
                at: self.text.len(),
                cut_end: false,
            });
        }
        group.range.end = self.text.len();
        self.groups.push(group);
    }

    /// Where an offset of the original file lands in the excerpt.
    pub fn map(&self, offset: usize) -> usize {
        for group in &self.groups {
            for line in &group.lines {
                if offset > line.line_end {
                    continue;
                }
                let shown = &line.original;
                let mut at = line.at + offset.clamp(shown.start, shown.end) - shown.start;
                if offset == line.line_end && line.cut_end {
                    at += CUT.len();
                }
                return at;
            }
        }
        self.text.len()
    }

    /// A span of the original file in excerpt coordinates.
    pub fn map_span(&self, source: &str, span: Span) -> SourceSpan {
        let span = shown_span(source, span);
        let start = self.map(span.start);
        let end = self.map(span.end).max(start);
        SourceSpan::new(start.into(), end - start)
    }

    fn group_of(&self, span: &SourceSpan) -> Option<&Group> {
        let (start, end) = (span.offset(), span.offset() + span.len());
        self.groups
            .iter()
            .find(|group| group.range.start <= start && end <= group.range.end)
    }

    /// The original line and byte column of an excerpt offset, 0-based, for the header.
    fn true_position(&self, group: &Group, offset: usize) -> (usize, usize) {
        let index = group
            .lines
            .iter()
            .rposition(|line| line.at <= offset)
            .unwrap_or(0);
        let line = &group.lines[index];
        let original = line.original.start + offset.saturating_sub(line.at);
        (
            group.first_line + index,
            original.saturating_sub(line.line_start),
        )
    }
}

impl SourceCode for Excerpt {
    fn read_span<'a>(
        &'a self,
        span: &SourceSpan,
        before: usize,
        after: usize,
    ) -> Result<Box<dyn SpanContents<'a> + 'a>, MietteError> {
        // A span across two groups would make miette draw the lines between them, which the
        // excerpt does not have: refusing it keeps the groups apart.
        let group = self.group_of(span).ok_or(MietteError::OutOfBounds)?;
        let text = &self.text[group.range.clone()];
        let local = SourceSpan::new((span.offset() - group.range.start).into(), span.len());
        let contents = text.read_span(&local, before, after)?;
        let data = contents.data();
        let data_start = data.as_ptr() as usize - self.text.as_ptr() as usize;
        let (line, column) = if before == 0 {
            self.true_position(group, span.offset())
        } else {
            (group.first_line + contents.line(), contents.column())
        };
        Ok(Box::new(MietteSpanContents::new_named(
            self.name.clone(),
            data,
            SourceSpan::new(data_start.into(), data.len()),
            line,
            column,
            group.first_line + contents.line_count(),
        )))
    }
}

/// A span as shown: within the file, on character boundaries, and cut to its first line
/// when it covers more than [`MAX_LABEL_LINES`] lines.
pub fn shown_span(source: &str, span: Span) -> Span {
    let start = floor_char_boundary(source, span.start);
    let end = floor_char_boundary(source, span.end).max(start);
    let within = &source[start..end];
    if within.bytes().filter(|&b| b == b'\n').count() < MAX_LABEL_LINES {
        return Span::new(start, end);
    }
    let first_end = within.find('\n').map_or(end, |cut| start + cut);
    Span::new(start, first_end)
}

/// The 0-based numbers of the first and last lines a span touches.
fn line_range(source: &str, span: Span) -> (usize, usize) {
    let first = count_newlines(&source[..span.start]);
    let last = first + count_newlines(&source[span.start..span.end]);
    (first, last)
}

fn count_newlines(text: &str) -> usize {
    text.bytes().filter(|&b| b == b'\n').count()
}

/// Walks the lines of a file forward, so that an excerpt's lines are found in one pass.
struct LineCursor<'a> {
    source: &'a str,
    /// The number and start of the line the cursor is on.
    number: usize,
    start: usize,
}

impl<'a> LineCursor<'a> {
    fn new(source: &'a str) -> LineCursor<'a> {
        LineCursor {
            source,
            number: 0,
            start: 0,
        }
    }

    /// The bytes of line `number` without its line break, or `None` past the last line;
    /// lines are asked for in increasing order.
    fn line(&mut self, number: usize) -> Option<Range<usize>> {
        while self.number < number {
            let next = self.source[self.start..].find('\n')?;
            self.start += next + 1;
            self.number += 1;
        }
        let rest = &self.source[self.start..];
        let mut end = self.start + rest.find('\n').unwrap_or(rest.len());
        if end > self.start && self.source.as_bytes()[end - 1] == b'\r' {
            end -= 1;
        }
        Some(self.start..end)
    }
}

/// The bytes of `line` shown: all of it when short, else [`LINE_WINDOW`] characters from a
/// little before the first label that starts on the line.
fn window(source: &str, line: Range<usize>, spans: &[Span]) -> Range<usize> {
    let text = &source[line.clone()];
    let length = text.chars().count();
    if length <= LINE_WINDOW {
        return line;
    }
    let anchor = spans
        .iter()
        .map(|span| shown_span(source, *span).start)
        .filter(|start| line.contains(start))
        .min()
        .unwrap_or(line.start);
    let anchor_char = source[line.start..anchor].chars().count();
    let first = anchor_char.saturating_sub(LEAD).min(length - LINE_WINDOW);
    let byte_at = |chars: usize| {
        text.char_indices()
            .nth(chars)
            .map_or(text.len(), |(index, _)| index)
    };
    line.start + byte_at(first)..line.start + byte_at(first + LINE_WINDOW)
}
