//! Tokens of the `.task` DSL, cut with nom.
//!
//! Lexing never fails: a character that starts no token becomes an error and is skipped,
//! an unterminated string runs to the end of its line, and lexing goes on.

use nom::bytes::complete::{take_while, take_while1};
use nom::character::complete::{char, satisfy};
use nom::combinator::recognize;
use nom::multi::many0_count;
use nom::number::complete::recognize_float;
use nom::sequence::pair;
use nom::{IResult, Parser};

use crate::errors::SyntaxError;
use crate::span::Span;

#[derive(Clone, Debug, PartialEq)]
pub enum Tok {
    /// `model`, `position.x`, `baxter.joint_min`.
    Ident(String),
    Number(f64),
    Str(String),
    /// A comment, from its `#` to the end of the line without trailing blanks.
    Comment(String),
    Eq,
    LBrace,
    RBrace,
    LBracket,
    RBracket,
    Comma,
    Semi,
    Slash,
    Caret,
    Newline,
    /// Text already reported as wrong (a malformed number); it stands for a value.
    Bad,
    Eof,
}

impl Tok {
    /// How the token is named in "I was expecting ..., found ..." messages.
    pub fn describe(&self) -> String {
        match self {
            Tok::Ident(name) => format!("`{name}`"),
            Tok::Number(_) => "a number".to_string(),
            Tok::Str(_) => "a string".to_string(),
            Tok::Comment(_) => "a comment".to_string(),
            Tok::Eq => "`=`".to_string(),
            Tok::LBrace => "`{`".to_string(),
            Tok::RBrace => "`}`".to_string(),
            Tok::LBracket => "`[`".to_string(),
            Tok::RBracket => "`]`".to_string(),
            Tok::Comma => "`,`".to_string(),
            Tok::Semi => "`;`".to_string(),
            Tok::Slash => "`/`".to_string(),
            Tok::Caret => "`^`".to_string(),
            Tok::Newline => "the end of the line".to_string(),
            Tok::Bad => "an invalid value".to_string(),
            Tok::Eof => "the end of the file".to_string(),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Token {
    pub tok: Tok,
    pub span: Span,
}

/// Cuts `source` into tokens. The last token is always [`Tok::Eof`].
pub fn lex(source: &str) -> (Vec<Token>, Vec<SyntaxError>) {
    let mut lexer = Lexer {
        source,
        rest: source,
        tokens: Vec::new(),
        errors: Vec::new(),
    };
    lexer.run();
    (lexer.tokens, lexer.errors)
}

struct Lexer<'a> {
    source: &'a str,
    rest: &'a str,
    tokens: Vec<Token>,
    errors: Vec<SyntaxError>,
}

impl<'a> Lexer<'a> {
    fn offset(&self) -> usize {
        self.source.len() - self.rest.len()
    }

    fn push(&mut self, tok: Tok, start: usize) {
        let span = Span::new(start, self.offset());
        self.tokens.push(Token { tok, span });
    }

    /// Moves past `len` bytes.
    fn advance(&mut self, len: usize) {
        self.rest = &self.rest[len..];
    }

    fn run(&mut self) {
        // A byte-order mark at the very start says only how the file was saved: drop it.
        if let Some(rest) = self.rest.strip_prefix(BOM) {
            self.rest = rest;
        }
        while let Some(first) = self.rest.chars().next() {
            let start = self.offset();
            match first {
                ' ' | '\t' | '\r' => self.advance(1),
                '\n' => {
                    self.advance(1);
                    self.push(Tok::Newline, start);
                }
                '#' => self.comment(start),
                '"' => self.string(start),
                '=' => self.punct(Tok::Eq, start),
                '{' => self.punct(Tok::LBrace, start),
                '}' => self.punct(Tok::RBrace, start),
                '[' => self.punct(Tok::LBracket, start),
                ']' => self.punct(Tok::RBracket, start),
                ',' => self.punct(Tok::Comma, start),
                ';' => self.punct(Tok::Semi, start),
                '/' => self.punct(Tok::Slash, start),
                '^' => self.punct(Tok::Caret, start),
                _ if starts_number(self.rest) => self.number(start),
                _ if first.is_ascii_alphabetic() || first == '_' => self.ident(start),
                _ => {
                    self.advance(first.len_utf8());
                    let span = Span::new(start, self.offset());
                    self.errors
                        .push(SyntaxError::UnexpectedCharacter { span, found: first });
                }
            }
        }
        let end = self.source.len();
        self.tokens.push(Token {
            tok: Tok::Eof,
            span: Span::new(end, end),
        });
    }

    fn punct(&mut self, tok: Tok, start: usize) {
        self.advance(1);
        self.push(tok, start);
    }

    fn comment(&mut self, start: usize) {
        let line_len = self.rest.find('\n').unwrap_or(self.rest.len());
        let text = self.rest[..line_len].trim_end_matches(is_blank).to_string();
        if let Some((index, found)) = text
            .char_indices()
            .find(|&(_, c)| is_forbidden_in_comment(c))
        {
            let span = Span::new(start + index, start + index + found.len_utf8());
            self.errors
                .push(SyntaxError::UnexpectedCharacter { span, found });
        }
        self.advance(line_len);
        self.push(Tok::Comment(text), start);
    }

    fn ident(&mut self, start: usize) {
        // `ident` cannot fail here: the first character was checked by the caller.
        if let Ok((rest, text)) = ident(self.rest) {
            let text = text.to_string();
            self.rest = rest;
            self.push(Tok::Ident(text), start);
        }
    }

    fn number(&mut self, start: usize) {
        let result: IResult<&str, &str> = recognize_float(self.rest);
        let Ok((rest, text)) = result else {
            // `starts_number` promised a digit; stay robust if nom disagrees.
            self.advance(1);
            return;
        };
        // A run like `1.2.3` or `1e5.2` continues right after the float: report it whole.
        let tail_len = rest
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(rest.len());
        if tail_len > 0 {
            let whole = &self.rest[..text.len() + tail_len];
            self.advance(whole.len());
            let span = Span::new(start, self.offset());
            self.errors.push(SyntaxError::InvalidNumber {
                span,
                text: whole.to_string(),
            });
            self.tokens.push(Token {
                tok: Tok::Bad,
                span,
            });
            return;
        }
        self.rest = rest;
        let span = Span::new(start, self.offset());
        match text.parse::<f64>() {
            Ok(value) if value.is_finite() => self.tokens.push(Token {
                tok: Tok::Number(value),
                span,
            }),
            _ => {
                self.errors.push(SyntaxError::InvalidNumber {
                    span,
                    text: text.to_string(),
                });
                self.tokens.push(Token {
                    tok: Tok::Bad,
                    span,
                });
            }
        }
    }

    /// A `"..."` string on one line, with the escapes `\"`, `\\`, `\n` and `\t`.
    fn string(&mut self, start: usize) {
        let mut value = String::new();
        let mut chars = self.rest.char_indices().skip(1);
        while let Some((index, c)) = chars.next() {
            match c {
                '"' => {
                    self.advance(index + 1);
                    self.push(Tok::Str(value), start);
                    return;
                }
                '\n' => break,
                '\\' => match chars.next() {
                    Some((_, '"')) => value.push('"'),
                    Some((_, '\\')) => value.push('\\'),
                    Some((_, 'n')) => value.push('\n'),
                    Some((_, 't')) => value.push('\t'),
                    Some((_, '\n')) | None => break,
                    Some((escape_index, escape)) => {
                        let span =
                            Span::new(start + index, start + escape_index + escape.len_utf8());
                        self.errors
                            .push(SyntaxError::InvalidEscape { span, escape });
                    }
                },
                _ => value.push(c),
            }
        }
        let line = &self.rest[..self.rest.find('\n').unwrap_or(self.rest.len())];
        let len = unterminated_len(line);
        let text = line[1..len].to_string();
        self.advance(len);
        let span = Span::new(start, self.offset());
        self.errors.push(SyntaxError::UnterminatedString { span });
        // The string still stands for a value, so that the statement around it parses.
        self.tokens.push(Token {
            tok: Tok::Str(text),
            span,
        });
    }
}

/// How much of a line an unterminated string takes: all of it, except closing brackets
/// after a space at its end (`files = "demo.csv }`), which most likely close the section.
fn unterminated_len(line: &str) -> usize {
    let trimmed = line.trim_end();
    let without_closers = trimmed.trim_end_matches(['}', ']', ',', ' ', '\t']);
    let cut = without_closers.len();
    let closers = &trimmed[cut..];
    if cut > 1 && !closers.is_empty() && closers.starts_with([' ', '\t']) {
        cut
    } else {
        line.len()
    }
}

/// The blanks a comment's end is trimmed of, in both syntaxes. Unicode spaces are kept:
/// the line separators among them must still be reported.
pub fn is_blank(c: char) -> bool {
    matches!(c, ' ' | '\t' | '\r')
}

/// The byte-order mark, accepted (and dropped) at the start of a file in both syntaxes.
pub const BOM: char = '\u{FEFF}';

/// Characters a comment may not hold, in both syntaxes: control characters other than tab
/// cannot be shown (and TOML forbids most of them), and the Unicode line and paragraph
/// separators (U+0085, U+2028, U+2029) would make an editor show a line the parser does
/// not see.
pub fn is_forbidden_in_comment(c: char) -> bool {
    (c.is_control() && c != '\t') || matches!(c, '\u{2028}' | '\u{2029}')
}

/// Whether a number starts here: a digit, or a sign or dot directly followed by one.
fn starts_number(text: &str) -> bool {
    let mut chars = text.chars();
    match chars.next() {
        Some(c) if c.is_ascii_digit() => true,
        Some('-') | Some('+') => match chars.next() {
            Some(c) if c.is_ascii_digit() => true,
            Some('.') => chars.next().is_some_and(|c| c.is_ascii_digit()),
            _ => false,
        },
        Some('.') => chars.next().is_some_and(|c| c.is_ascii_digit()),
        _ => false,
    }
}

fn is_word_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// An identifier, possibly dotted: `valve_start.p.x`. Segments after a dot may start with a
/// digit, as in the column `joints.1`.
fn ident(input: &str) -> IResult<&str, &str> {
    recognize(pair(
        pair(
            satisfy(|c| c.is_ascii_alphabetic() || c == '_'),
            take_while(is_word_char),
        ),
        many0_count(pair(char('.'), take_while1(is_word_char))),
    ))
    .parse(input)
}

/// Whether `text` can be written bare in the DSL as a (possibly dotted) name.
pub fn is_path(text: &str) -> bool {
    matches!(ident(text), Ok(("", _))) && !matches!(text, "true" | "false")
}

/// Whether `text` is a plain identifier (no dots), usable as a key or a name.
pub fn is_identifier(text: &str) -> bool {
    matches!(ident(text), Ok(("", _))) && !text.contains('.')
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toks(source: &str) -> Vec<Tok> {
        let (tokens, errors) = lex(source);
        assert!(errors.is_empty(), "{errors:?}");
        tokens.into_iter().map(|token| token.tok).collect()
    }

    #[test]
    fn lexes_a_statement_with_a_unit() {
        assert_eq!(
            toks("dt = 0.1 s # step\n"),
            vec![
                Tok::Ident("dt".into()),
                Tok::Eq,
                Tok::Number(0.1),
                Tok::Ident("s".into()),
                Tok::Comment("# step".into()),
                Tok::Newline,
                Tok::Eof
            ]
        );
    }

    #[test]
    fn lexes_dotted_names_negative_numbers_and_rates() {
        assert_eq!(
            toks("[-0.5, .5e-3] m/s^2 valve.p.x joints.1"),
            vec![
                Tok::LBracket,
                Tok::Number(-0.5),
                Tok::Comma,
                Tok::Number(0.5e-3),
                Tok::RBracket,
                Tok::Ident("m".into()),
                Tok::Slash,
                Tok::Ident("s".into()),
                Tok::Caret,
                Tok::Number(2.0),
                Tok::Ident("valve.p.x".into()),
                Tok::Ident("joints.1".into()),
                Tok::Eof
            ]
        );
    }

    #[test]
    fn reports_bad_input_and_goes_on() {
        let (tokens, errors) = lex("a = $ \"open\nb = 1.2.3\n");
        assert!(matches!(
            errors[0],
            SyntaxError::UnexpectedCharacter { found: '$', .. }
        ));
        assert!(matches!(errors[1], SyntaxError::UnterminatedString { .. }));
        let (inline, _) = lex("x { a = \"open }\n");
        assert!(
            inline.iter().any(|t| t.tok == Tok::RBrace),
            "the closing brace is not swallowed"
        );
        assert!(matches!(errors[2], SyntaxError::InvalidNumber { .. }));
        assert!(
            tokens.iter().any(|t| t.tok == Tok::Bad),
            "the bad number still stands for a value"
        );
        assert_eq!(tokens.last().map(|t| &t.tok), Some(&Tok::Eof));
    }

    #[test]
    fn a_leading_byte_order_mark_is_dropped_and_any_other_is_an_error() {
        assert_eq!(toks("\u{FEFF}a"), vec![Tok::Ident("a".into()), Tok::Eof]);
        let (_, errors) = lex("a\u{FEFF}");
        assert!(matches!(
            errors[0],
            SyntaxError::UnexpectedCharacter { found: BOM, .. }
        ));
    }

    #[test]
    fn line_separators_are_errors_even_in_comments() {
        for separator in ['\u{85}', '\u{2028}', '\u{2029}'] {
            for source in [
                format!("a = 1 # x{separator}y"),
                format!("a = 1 {separator}"),
            ] {
                let (_, errors) = lex(&source);
                assert!(
                    matches!(errors[..], [SyntaxError::UnexpectedCharacter { found, .. }] if found == separator),
                    "{source:?}: {errors:?}"
                );
            }
        }
    }

    #[test]
    fn strings_unescape() {
        assert_eq!(toks(r#""a\"b\\c""#)[0], Tok::Str("a\"b\\c".into()));
    }

    #[test]
    fn identifiers_for_keys() {
        assert!(is_identifier("valve_start"));
        assert!(is_identifier("_x1"));
        assert!(!is_identifier("valve start"));
        assert!(!is_identifier("a.b"));
        assert!(!is_identifier("1a"));
        assert!(!is_identifier(""));
    }
}
