//! The `.task` grammar: statements into a raw [`Table`] tree, recovering at statement
//! boundaries so that one run reports every syntax error.
//!
//! ```text
//! file       = statement*
//! statement  = "task" NAME
//!            | "use" STRING "as" NAME
//!            | KEY "=" value              # dt = 0.1 s
//!            | KEY table                  # model { k = 7 }
//!            | KEY NAME "=" value         # let joint_min = [...] rad
//!            | KEY NAME table             # frame valve_start { from = columns }
//! table      = "{" (statement (NEWLINE | "," | ";")*)* "}"
//! value      = NUMBER unit? | "[" (value ","?)* "]" unit? | STRING | NAME | "true" | "false" | table
//! unit       = NAME ("/" NAME ("^" NUMBER)?)?
//! ```
//!
//! `KEY NAME ...` statements are entries of the table `KEY`, so `frame a {..}` followed by
//! `frame b {..}` is the table `frame` with the entries `a` and `b`, as in TOML.

use crate::ast::{Entry, List, Number, Table, Trivia, Value};
use crate::dsl::lexer::{Tok, Token, lex};
use crate::errors::SyntaxError;
use crate::span::{Span, Spanned};
use crate::units::Unit;

/// How deep `[` and `{` may nest. Task files need three or four levels; the limit keeps a
/// hostile input from overflowing the stack.
pub const MAX_DEPTH: usize = 16;

/// Parses a whole `.task` file into a raw tree (not yet checked against the schema).
pub fn parse(source: &str) -> (Table, Vec<SyntaxError>) {
    let (tokens, mut errors) = lex(source);
    let mut parser = Parser {
        tokens: &tokens,
        pos: 0,
        errors: Vec::new(),
        value_comments: Vec::new(),
    };
    let mut table = parser.table_body(None, 0);
    // With a bracket missing, entries may sit in the wrong table: do not let later phases
    // call keys missing that are only misplaced.
    if parser.errors.iter().any(|error| {
        matches!(
            error,
            SyntaxError::Unclosed { .. } | SyntaxError::Unmatched { .. }
        )
    }) {
        table.recovered = true;
    }
    errors.append(&mut parser.errors);
    (table, errors)
}

/// Parses the text of one value, as TOML strings hold them (`"0.1 s"`, `"[0, 0, 1] m"`).
/// Spans are relative to the start of `text`.
pub fn parse_value(text: &str) -> Result<Spanned<Value>, Vec<SyntaxError>> {
    let (tokens, mut errors) = lex(text);
    let mut parser = Parser {
        tokens: &tokens,
        pos: 0,
        errors: Vec::new(),
        value_comments: Vec::new(),
    };
    let value = parser.value(0);
    if value.is_ok() && parser.peek().tok != Tok::Eof {
        parser.expected("the end of the value");
    }
    errors.append(&mut parser.errors);
    match value {
        Ok(value) if errors.is_empty() => Ok(value),
        _ => Err(errors),
    }
}

struct Parser<'t> {
    tokens: &'t [Token],
    pos: usize,
    errors: Vec<SyntaxError>,
    /// Comments met inside a list of the statement being parsed. A list has no place for
    /// them in the tree, so they go above the statement's entry instead of being lost.
    value_comments: Vec<String>,
}

/// Where the last statement of a table went: the index of its entry, and for a
/// `KEY NAME ...` statement the index of the item in the table `KEY`.
type Placed = (usize, Option<usize>);

/// The entry a statement was placed in, to give it the comment at the end of its line.
fn placed_entry(table: &mut Table, placed: Placed) -> Option<&mut Entry> {
    let entry = table.entries.get_mut(placed.0)?;
    match placed.1 {
        None => Some(entry),
        Some(item) => match &mut entry.value.node {
            Value::Table(group) => group.entries.get_mut(item),
            _ => None,
        },
    }
}

/// A statement could not be parsed; the error is already recorded.
struct Failed;

/// A parsed statement before it is placed in its table.
struct Statement {
    key: Spanned<String>,
    name: Option<Spanned<String>>,
    value: Spanned<Value>,
}

impl<'t> Parser<'t> {
    fn peek(&self) -> &Token {
        // The token list always ends with Eof and `bump` never moves past it.
        &self.tokens[self.pos.min(self.tokens.len() - 1)]
    }

    fn peek_at(&self, ahead: usize) -> &Tok {
        &self.tokens[(self.pos + ahead).min(self.tokens.len() - 1)].tok
    }

    fn bump(&mut self) -> Token {
        let token = self.peek().clone();
        if token.tok != Tok::Eof {
            self.pos += 1;
        }
        token
    }

    fn expected(&mut self, expected: &str) -> Failed {
        let token = self.peek().clone();
        self.errors.push(SyntaxError::Expected {
            span: token.span,
            expected: expected.to_string(),
            found: token.tok.describe(),
        });
        Failed
    }

    /// The entries up to the closing `}` (when `open` is the span of a `{`) or to the end of
    /// the file.
    fn table_body(&mut self, open: Option<Span>, depth: usize) -> Table {
        let mut table = Table::default();
        let mut pending = Trivia::default();
        let mut newlines = 0;
        // The statement on the current line, which a comment at its end belongs to.
        let mut on_this_line: Option<Placed> = None;
        loop {
            let token = self.peek().clone();
            match token.tok {
                Tok::Newline => {
                    self.bump();
                    newlines += 1;
                    on_this_line = None;
                }
                Tok::Comment(text) => {
                    self.bump();
                    match on_this_line.and_then(|placed| placed_entry(&mut table, placed)) {
                        Some(last) => last.trivia.trailing = Some(text),
                        None => {
                            if pending.comments.is_empty() {
                                pending.blank_before = newlines >= 2 && !table.entries.is_empty();
                            } else if newlines >= 2 {
                                pending.comments.push(String::new());
                            }
                            pending.comments.push(text);
                        }
                    }
                    newlines = 0;
                }
                Tok::Comma | Tok::Semi => {
                    self.bump();
                }
                Tok::RBrace if open.is_some() => {
                    self.bump();
                    break;
                }
                Tok::RBrace => {
                    self.bump();
                    self.errors.push(SyntaxError::Unmatched {
                        span: token.span,
                        delimiter: '}',
                    });
                }
                Tok::Eof => {
                    if let Some(open) = open {
                        self.errors.push(SyntaxError::Unclosed {
                            open,
                            delimiter: '{',
                            at_end: token.span,
                        });
                    }
                    break;
                }
                _ => {
                    let mut trivia = std::mem::take(&mut pending);
                    if trivia.comments.is_empty() {
                        trivia.blank_before = newlines >= 2 && !table.entries.is_empty();
                    } else if newlines >= 2 {
                        trivia.comments.push(String::new());
                    }
                    newlines = 0;
                    match self.statement(depth) {
                        Ok(statement) => {
                            trivia.comments.append(&mut self.value_comments);
                            on_this_line = self.place(&mut table, statement, trivia);
                            self.end_of_statement();
                        }
                        Err(Failed) => {
                            self.value_comments.clear();
                            table.recovered = true;
                            on_this_line = None;
                            self.recover();
                        }
                    }
                }
            }
        }
        table.trailing_comments = pending.comments;
        table
    }

    /// After a statement only a separator, a comment, a `}` or the end may follow.
    fn end_of_statement(&mut self) {
        match self.peek().tok {
            Tok::Newline | Tok::Comma | Tok::Semi | Tok::Comment(_) | Tok::RBrace | Tok::Eof => {}
            _ => {
                self.expected("the end of the line");
                self.recover();
            }
        }
    }

    /// Skips to the next statement boundary at this nesting level.
    fn recover(&mut self) {
        let mut depth = 0usize;
        loop {
            match self.peek().tok {
                Tok::Eof => return,
                // The `}` closes the table this statement is in: leave it to `table_body`.
                Tok::Newline | Tok::Comma | Tok::Semi | Tok::RBrace if depth == 0 => return,
                Tok::RBracket if depth == 0 => {
                    self.bump();
                }
                Tok::LBrace | Tok::LBracket => {
                    depth += 1;
                    self.bump();
                }
                Tok::RBrace | Tok::RBracket => {
                    depth -= 1;
                    self.bump();
                }
                _ => {
                    self.bump();
                }
            }
        }
    }

    fn statement(&mut self, depth: usize) -> Result<Statement, Failed> {
        let token = self.peek().clone();
        let Tok::Ident(key) = &token.tok else {
            return Err(self.expected("a key"));
        };
        if key.contains('.') {
            return Err(self.expected("a key (a single name, without dots)"));
        }
        let key = Spanned::new(key.clone(), token.span);
        self.bump();
        if key.node == "task" && matches!(self.peek().tok, Tok::Ident(_)) && !self.follows_value() {
            let name = self.name()?;
            let span = name.span;
            return Ok(Statement {
                key,
                name: None,
                value: Spanned::new(Value::Name(name.node), span),
            });
        }
        if key.node == "use" && matches!(self.peek().tok, Tok::Str(_)) {
            return self.use_statement(key);
        }
        let name = match self.peek().tok {
            Tok::Ident(_) => Some(self.name()?),
            _ => None,
        };
        let value = match self.peek().tok {
            Tok::Eq => {
                self.bump();
                self.value(depth)?
            }
            Tok::LBrace => self.table_value(depth)?,
            _ => {
                let expected = match &name {
                    Some(name) => format!("`=` or `{{` after `{} {}`", key.node, name.node),
                    None => format!("`=` or `{{` after `{}`", key.node),
                };
                return Err(self.expected(&expected));
            }
        };
        Ok(Statement { key, name, value })
    }

    /// Whether the token after the current name starts a value (`task = x` is a plain entry,
    /// `task x` names the task).
    fn follows_value(&self) -> bool {
        matches!(self.peek_at(1), Tok::Eq | Tok::LBrace)
    }

    fn name(&mut self) -> Result<Spanned<String>, Failed> {
        let token = self.peek().clone();
        match token.tok {
            Tok::Ident(name) if !name.contains('.') => {
                self.bump();
                Ok(Spanned::new(name, token.span))
            }
            _ => Err(self.expected("a name")),
        }
    }

    /// `use "robots/baxter.task" as baxter` is the entry `use.baxter = "robots/baxter.task"`.
    fn use_statement(&mut self, key: Spanned<String>) -> Result<Statement, Failed> {
        let path = self.bump();
        let Tok::Str(text) = path.tok else {
            return Err(self.expected("a path in quotes"));
        };
        match self.peek().tok.clone() {
            Tok::Ident(word) if word == "as" => {
                self.bump();
            }
            _ => return Err(self.expected("`as` and a namespace name")),
        }
        let name = self.name()?;
        Ok(Statement {
            key,
            name: Some(name),
            value: Spanned::new(Value::Str(text), path.span),
        })
    }

    fn table_value(&mut self, depth: usize) -> Result<Spanned<Value>, Failed> {
        let open = self.bump().span;
        if depth >= MAX_DEPTH {
            self.errors.push(SyntaxError::TooDeep { span: open });
            return Err(Failed);
        }
        let table = self.table_body(Some(open), depth + 1);
        let close = self.tokens[self.pos.saturating_sub(1)].span;
        Ok(Spanned::new(Value::Table(table), open.cover(close)))
    }

    fn value(&mut self, depth: usize) -> Result<Spanned<Value>, Failed> {
        let token = self.peek().clone();
        match token.tok {
            Tok::Number(value) => {
                self.bump();
                let unit = self.unit();
                let span = unit.as_ref().map_or(token.span, |unit| match unit {
                    Ok(unit) => token.span.cover(unit.span),
                    Err(span) => token.span.cover(*span),
                });
                Ok(Spanned::new(
                    match unit {
                        None => Value::Number(Number { value, unit: None }),
                        Some(Ok(unit)) => Value::Number(Number {
                            value,
                            unit: Some(unit),
                        }),
                        Some(Err(_)) => Value::Error,
                    },
                    span,
                ))
            }
            Tok::Str(text) => {
                self.bump();
                Ok(Spanned::new(Value::Str(text), token.span))
            }
            Tok::Ident(name) => {
                self.bump();
                let value = match name.as_str() {
                    "true" => Value::Bool(true),
                    "false" => Value::Bool(false),
                    _ => Value::Name(name),
                };
                Ok(Spanned::new(value, token.span))
            }
            Tok::LBracket => self.list(depth),
            Tok::LBrace => self.table_value(depth),
            Tok::Bad => {
                self.bump();
                // The unit of a bad number belongs to it: `1e999 s` is one mistake.
                let _ = self.unit();
                Ok(Spanned::new(Value::Error, token.span))
            }
            _ => Err(self.expected("a value")),
        }
    }

    fn list(&mut self, depth: usize) -> Result<Spanned<Value>, Failed> {
        let open = self.bump().span;
        if depth >= MAX_DEPTH {
            self.errors.push(SyntaxError::TooDeep { span: open });
            return Err(Failed);
        }
        let mut items = Vec::new();
        let close = loop {
            self.skip_layout();
            let token = self.peek().clone();
            match token.tok {
                Tok::RBracket => {
                    self.bump();
                    break token.span;
                }
                Tok::Eof | Tok::RBrace => return Err(self.unclosed_list(open, token.span)),
                _ => {}
            }
            items.push(self.value(depth + 1)?);
            self.skip_layout();
            let token = self.peek().clone();
            match token.tok {
                Tok::Comma => {
                    self.bump();
                }
                Tok::RBracket => {}
                Tok::Eof | Tok::RBrace => return Err(self.unclosed_list(open, token.span)),
                _ => return Err(self.expected("`,` or `]`")),
            }
        };
        let unit = self.unit();
        let span = match &unit {
            Some(Ok(unit)) => open.cover(unit.span),
            Some(Err(span)) => open.cover(*span),
            None => open.cover(close),
        };
        let value = match unit {
            None => Value::List(List { items, unit: None }),
            Some(Ok(unit)) => Value::List(List {
                items,
                unit: Some(unit),
            }),
            Some(Err(_)) => Value::Error,
        };
        Ok(Spanned::new(value, span))
    }

    fn unclosed_list(&mut self, open: Span, at_end: Span) -> Failed {
        self.errors.push(SyntaxError::Unclosed {
            open,
            delimiter: '[',
            at_end,
        });
        Failed
    }

    /// Newlines inside brackets carry no meaning; comments there are kept for the entry.
    fn skip_layout(&mut self) {
        loop {
            match self.peek().tok.clone() {
                Tok::Newline => {}
                Tok::Comment(text) => self.value_comments.push(text),
                _ => return,
            }
            self.bump();
        }
    }

    /// A unit right after a number or list: `s`, `m/s`, `rad/s^2`. `Some(Err(span))` is a
    /// unit that was written but is unknown (already reported).
    fn unit(&mut self) -> Option<Result<Spanned<Unit>, Span>> {
        let first = self.peek().clone();
        let Tok::Ident(numerator) = &first.tok else {
            return None;
        };
        if matches!(numerator.as_str(), "true" | "false") {
            return None;
        }
        self.bump();
        let mut written = numerator.clone();
        let mut span = first.span;
        if self.peek().tok == Tok::Slash {
            span = span.cover(self.bump().span);
            let denominator = self.peek().clone();
            if let Tok::Ident(text) = &denominator.tok {
                self.bump();
                written.push('/');
                written.push_str(text);
                span = span.cover(denominator.span);
                if self.peek().tok == Tok::Caret {
                    span = span.cover(self.bump().span);
                    let power = self.peek().clone();
                    if let Tok::Number(power_value) = power.tok {
                        self.bump();
                        written.push_str(&format!("^{power_value}"));
                        span = span.cover(power.span);
                    } else {
                        written.push('^');
                    }
                }
            } else {
                written.push('/');
            }
        }
        match Unit::from_symbol(&written) {
            Some(unit) => Some(Ok(Spanned::new(unit, span))),
            None => {
                let suggestion = Unit::suggest(&written).map(str::to_string);
                self.errors.push(SyntaxError::UnknownUnit {
                    span,
                    written,
                    suggestion,
                });
                Some(Err(span))
            }
        }
    }

    /// Puts a statement into `table`; `KEY NAME ...` goes into the table `KEY`. Returns
    /// where it went, or `None` when it was dropped as a duplicate.
    fn place(&mut self, table: &mut Table, statement: Statement, trivia: Trivia) -> Option<Placed> {
        let Statement { key, name, value } = statement;
        let Some(name) = name else {
            table.entries.push(Entry { key, value, trivia });
            return Some((table.entries.len() - 1, None));
        };
        let inner = Entry {
            key: name,
            value,
            trivia,
        };
        let existing = table
            .entries
            .iter()
            .position(|entry| entry.key.node == key.node);
        let Some(index) = existing else {
            let span = key.span.cover(inner.value.span);
            let group = Table {
                entries: vec![inner],
                ..Table::default()
            };
            table.entries.push(Entry {
                key,
                value: Spanned::new(Value::Table(group), span),
                trivia: Trivia::default(),
            });
            return Some((table.entries.len() - 1, Some(0)));
        };
        let entry = &mut table.entries[index];
        match &mut entry.value {
            Spanned {
                node: Value::Table(group),
                span,
            } => {
                *span = span.cover(inner.value.span);
                group.entries.push(inner);
                Some((index, Some(group.entries.len() - 1)))
            }
            _ => {
                self.errors.push(SyntaxError::DuplicateKey {
                    first: entry.key.span,
                    second: key.span,
                    key: key.node,
                });
                table.recovered = true;
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_ok(source: &str) -> Table {
        let (table, errors) = parse(source);
        assert!(errors.is_empty(), "{errors:#?}");
        table
    }

    fn codes(source: &str) -> Vec<&'static str> {
        parse(source)
            .1
            .into_iter()
            .map(|error| error.into_diagnostic().code)
            .collect()
    }

    #[test]
    fn statements_of_every_form() {
        let table = parse_ok(
            "task valve\nuse \"robots/baxter.task\" as baxter\ndt = 0.1 s\n\
             model { k = 7, alpha = 1 }\nframe a { from = columns }\nframe b { from = identity }\n\
             let lo = [-1, -2] rad\n",
        );
        let keys: Vec<&str> = table.entries.iter().map(|e| e.key.node.as_str()).collect();
        assert_eq!(keys, ["task", "use", "dt", "model", "frame", "let"]);
        assert_eq!(
            table.get("task").unwrap().value.node,
            Value::Name("valve".into())
        );
        let frames = table.table("frame").unwrap();
        assert_eq!(frames.entries.len(), 2);
        let uses = table.table("use").unwrap();
        assert_eq!(
            uses.get("baxter").unwrap().value.node,
            Value::Str("robots/baxter.task".into())
        );
    }

    #[test]
    fn units_attach_to_numbers_and_lists() {
        let table = parse_ok("a = 2 m/s^2\nb = [1, 2] deg\n");
        let Value::Number(number) = &table.get("a").unwrap().value.node else {
            panic!()
        };
        assert_eq!(
            number.unit.as_ref().unwrap().node,
            Unit::MetrePerSecondSquared
        );
        let Value::List(list) = &table.get("b").unwrap().value.node else {
            panic!()
        };
        assert_eq!(list.unit.as_ref().unwrap().node, Unit::Degree);
        assert_eq!(list.items.len(), 2);
    }

    #[test]
    fn comments_and_blank_lines_are_kept_as_trivia() {
        let table = parse_ok("# header\n\n# about a\na = 1 # one\n\nb = 2\n# the end\n");
        let a = table.get("a").unwrap();
        assert_eq!(a.trivia.comments, ["# header", "", "# about a"]);
        assert_eq!(a.trivia.trailing.as_deref(), Some("# one"));
        assert!(table.get("b").unwrap().trivia.blank_before);
        assert_eq!(table.trailing_comments, ["# the end"]);
    }

    #[test]
    fn a_comment_after_a_named_item_is_the_item_s() {
        let table = parse_ok("frame a { from = columns } # the start\nlet x = 1 # one\n");
        let frame = table.table("frame").unwrap().get("a").unwrap();
        assert_eq!(frame.trivia.trailing.as_deref(), Some("# the start"));
        let x = table.table("let").unwrap().get("x").unwrap();
        assert_eq!(x.trivia.trailing.as_deref(), Some("# one"));
    }

    #[test]
    fn comments_inside_a_list_go_above_its_entry() {
        let table = parse_ok("# above\na = [1, # one\n  2] # after\n");
        let a = table.get("a").unwrap();
        assert_eq!(a.trivia.comments, ["# above", "# one"]);
        assert_eq!(a.trivia.trailing.as_deref(), Some("# after"));
    }

    #[test]
    fn recovers_at_statement_boundaries_and_reports_all() {
        let source = "dt = = 1\nmodel {\n  k = \n  alpha = 1\n}\nx = 5 parsecs\n";
        let (table, errors) = parse(source);
        assert_eq!(errors.len(), 3, "{errors:#?}");
        // The statements after the errors are still there.
        assert!(table.table("model").unwrap().get("alpha").is_some());
        assert_eq!(table.get("x").unwrap().value.node, Value::Error);
    }

    #[test]
    fn unclosed_and_unmatched_delimiters() {
        assert_eq!(codes("model {\n k = 7\n"), ["E0007"]);
        assert_eq!(codes("a = [1, 2\n"), ["E0007"]);
        assert_eq!(codes("}\na = 1\n"), ["E0008"]);
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_crash() {
        let source = format!("a = {}1{}", "[".repeat(10_000), "]".repeat(10_000));
        assert_eq!(codes(&source), ["E0015"]);
    }

    #[test]
    fn value_text_parses_alone() {
        let value = parse_value("[0.6, -0.2, 0] m").unwrap();
        assert!(matches!(value.node, Value::List(_)));
        assert_eq!(value.span, Span::new(0, 16));
        assert!(parse_value("0.1 s extra").is_err());
    }
}
