//! The canonical pretty printer, to either syntax.
//!
//! Printing a normalised AST and reading the text back gives the same AST, in both
//! syntaxes; printing is idempotent. Layout follows fixed rules: two-space indents, a
//! root-level section always spans lines, a nested table or a named item stays on one line
//! when it fits in [`WIDTH`] columns and carries no comments. Comments and blank lines the
//! author wrote are kept.

use std::fmt::Write;

use crate::ast::{Entry, List, Number, Table, Trivia, Value};
use crate::schema::{ROOT, Shape};

/// Lines are kept within this many columns where a table can be put on one line.
pub const WIDTH: usize = 90;

/// Prints the AST as a `.task` file.
pub fn to_dsl(root: &Table) -> String {
    let mut out = String::new();
    let mut previous_was_block = false;
    let mut previous_was_group = false;
    let mut first = true;
    for entry in &root.entries {
        let named = is_named(&entry.key.node);
        match (&entry.value.node, named) {
            (Value::Table(group), true) => {
                for (index, item) in group.entries.iter().enumerate() {
                    let text = dsl_named_item(&entry.key.node, item);
                    let block = text.contains('\n');
                    // In TOML a group starts under a header, and so does every item that is
                    // a table: a blank line there is always written, and means nothing.
                    let blank = index == 0
                        || (item.trivia.blank_before
                            && !matches!(item.value.node, Value::Table(_)));
                    separate(&mut out, blank, first, previous_was_block || block);
                    write_comments(&mut out, &item.trivia.comments, "");
                    out.push_str(&text);
                    push_trailing(&mut out, &item.trivia);
                    out.push('\n');
                    previous_was_block = block;
                    previous_was_group = true;
                    first = false;
                }
            }
            (value, _) => {
                let text = match value {
                    Value::Table(table) => {
                        format!("{} {}", entry.key.node, dsl_block(table, 0, 1))
                    }
                    _ if entry.key.node == "task" => format!("task {}", dsl_value(value)),
                    _ => format!("{} = {}", entry.key.node, dsl_value(value)),
                };
                let block = text.contains('\n');
                // TOML writes a group's items under its header after every plain entry, so
                // nothing there can say whether a blank line followed the group: one always
                // does.
                separate(
                    &mut out,
                    entry.trivia.blank_before || previous_was_group,
                    first,
                    previous_was_block || block,
                );
                previous_was_group = false;
                write_comments(&mut out, &entry.trivia.comments, "");
                out.push_str(&text);
                push_trailing(&mut out, &entry.trivia);
                out.push('\n');
                previous_was_block = block;
                first = false;
            }
        }
    }
    if !root.trailing_comments.is_empty() {
        if !first {
            out.push('\n');
        }
        write_comments(&mut out, &root.trailing_comments, "");
    }
    out
}

fn is_named(key: &str) -> bool {
    ROOT.iter()
        .any(|field| field.key == key && matches!(field.shape, Shape::Map { named: true, .. }))
}

/// `use "path" as ns`, `let name = value`, `frame name { ... }`.
fn dsl_named_item(kind: &str, item: &Entry) -> String {
    let name = &item.key.node;
    match (&item.value.node, kind) {
        (Value::Str(path), "use") => format!("use {} as {name}", dsl_string(path)),
        (Value::Table(table), _) => {
            let inline = format!("{kind} {name} {}", dsl_inline_table(table));
            if fits_inline(table) && inline.len() <= WIDTH {
                inline
            } else {
                format!("{kind} {name} {}", dsl_block(table, 0, 2))
            }
        }
        (value, _) => format!("{kind} {name} = {}", dsl_value(value)),
    }
}

/// A blank line before an entry when its author left one, and around multi-line blocks.
fn separate(out: &mut String, blank_before: bool, first: bool, around_block: bool) {
    if !first && (blank_before || around_block) {
        out.push('\n');
    }
}

/// Comment lines as the author wrote them; an empty one is a blank line.
fn write_comments(out: &mut String, comments: &[String], indent: &str) {
    for comment in comments {
        if comment.is_empty() {
            out.push('\n');
        } else {
            let _ = writeln!(out, "{indent}{comment}");
        }
    }
}

/// The comments before the `}` of a block, or after a TOML table's lines: blank lines
/// between them are not kept, since TOML could not tell them from the end of the table.
fn write_closing_comments(out: &mut String, comments: &[String], indent: &str) {
    for comment in comments.iter().filter(|comment| !comment.is_empty()) {
        let _ = writeln!(out, "{indent}{comment}");
    }
}

fn push_trailing(out: &mut String, trivia: &Trivia) {
    if let Some(comment) = &trivia.trailing {
        let _ = write!(out, " {comment}");
    }
}

/// Whether a table may be written on one line: no comments and no blank lines between its
/// entries, which a line could not keep.
fn fits_inline(table: &Table) -> bool {
    table.trailing_comments.is_empty()
        && table.entries.iter().enumerate().all(|(index, entry)| {
            entry.trivia.comments.is_empty()
                && entry.trivia.trailing.is_none()
                && (index == 0 || !entry.trivia.blank_before)
                && match &entry.value.node {
                    Value::Table(inner) => fits_inline(inner),
                    _ => true,
                }
        })
}

fn dsl_inline_table(table: &Table) -> String {
    if table.entries.is_empty() {
        return "{}".to_string();
    }
    let parts: Vec<String> = table.entries.iter().map(dsl_entry_inline).collect();
    format!("{{ {} }}", parts.join(", "))
}

fn dsl_entry_inline(entry: &Entry) -> String {
    match &entry.value.node {
        Value::Table(table) => format!("{} {}", entry.key.node, dsl_inline_table(table)),
        value => format!("{} = {}", entry.key.node, dsl_value(value)),
    }
}

/// A `{ ... }` block over several lines; `depth` is the nesting of the line it opens on,
/// `keys` the number of keys of the table's path in TOML (`model.em` has two).
fn dsl_block(table: &Table, depth: usize, keys: usize) -> String {
    let indent = "  ".repeat(depth + 1);
    let mut out = String::from("{\n");
    for (index, entry) in table.entries.iter().enumerate() {
        // TOML writes a blank line above every header whatever the author left there, so
        // the blank lines above tables that get one are not kept in either syntax.
        let header = match &entry.value.node {
            Value::Table(inner) => is_toml_header(keys, inner),
            _ => false,
        };
        if index > 0 && entry.trivia.blank_before && !header {
            out.push('\n');
        }
        write_comments(&mut out, &entry.trivia.comments, &indent);
        out.push_str(&indent);
        match &entry.value.node {
            Value::Table(inner) => {
                let inline = dsl_entry_inline(entry);
                if fits_inline(inner) && indent.len() + inline.len() <= WIDTH {
                    out.push_str(&inline);
                } else {
                    let block = dsl_block(inner, depth + 1, keys + 1);
                    let _ = write!(out, "{} {block}", entry.key.node);
                }
            }
            value => {
                let _ = write!(out, "{} = {}", entry.key.node, dsl_value(value));
            }
        }
        push_trailing(&mut out, &entry.trivia);
        out.push('\n');
    }
    write_closing_comments(&mut out, &table.trailing_comments, &indent);
    out.push_str(&"  ".repeat(depth));
    out.push('}');
    out
}

fn dsl_value(value: &Value) -> String {
    match value {
        Value::Number(number) => number_text(number),
        Value::List(list) => list_text(list, dsl_value),
        Value::Str(text) => dsl_string(text),
        Value::Name(name) => name.clone(),
        Value::Bool(flag) => flag.to_string(),
        Value::Table(table) => dsl_inline_table(table),
        // Files with errors are not formatted; this keeps the printer total.
        Value::Error => "?".to_string(),
    }
}

fn number_text(number: &Number) -> String {
    let mut text = float_text(number.value);
    if let Some(unit) = &number.unit {
        text.push(' ');
        text.push_str(unit.node.symbol());
    }
    text
}

fn list_text(list: &List, item_text: fn(&Value) -> String) -> String {
    let items: Vec<String> = list
        .items
        .iter()
        .map(|item| item_text(&item.node))
        .collect();
    let mut text = format!("[{}]", items.join(", "));
    if let Some(unit) = &list.unit {
        text.push(' ');
        text.push_str(unit.node.symbol());
    }
    text
}

/// The shortest text that reads back as exactly `value`: whole numbers without a fraction,
/// others in Rust's round-trip form (`0.1`, `1e-6`).
pub fn float_text(value: f64) -> String {
    // `-0` would read back as the integer 0 in TOML: the sign is kept with a fraction.
    if value == 0.0 && value.is_sign_negative() {
        return "-0.0".to_string();
    }
    if value.fract() == 0.0 && value.abs() < 1e15 {
        return format!("{value}");
    }
    let plain = format!("{value:?}");
    let exponent = format!("{value:e}");
    if exponent.len() < plain.len() {
        exponent
    } else {
        plain
    }
}

fn dsl_string(text: &str) -> String {
    quoted(text, false)
}

/// A double-quoted string with `"`, `\`, newline and tab escaped. TOML also forbids raw
/// control characters, which become `\uXXXX`; the DSL keeps them as they are.
fn quoted(text: &str, escape_controls: bool) -> String {
    let mut out = String::with_capacity(text.len() + 2);
    out.push('"');
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c if escape_controls && c.is_control() => {
                let _ = write!(out, "\\u{:04X}", c as u32);
            }
            _ => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Prints the AST as a `.toml` file.
pub fn to_toml(root: &Table) -> String {
    let mut out = String::new();
    toml_table(&mut out, root, &[]);
    if !root.trailing_comments.is_empty() {
        if !out.is_empty() {
            out.push('\n');
        }
        write_comments(&mut out, &root.trailing_comments, "");
    }
    out
}

/// Whether an entry's table value is written under its own `[header]` in TOML, given the
/// number of keys of the table the entry is in: sections and named items always are, a
/// deeper table (such as one limit) only when it carries comments, which an inline table
/// has no room for. The DSL printer asks the same question, so that both syntaxes keep the
/// same layout facts.
fn is_toml_header(depth: usize, table: &Table) -> bool {
    depth < 2 || !fits_inline(table)
}

/// Writes the plain entries of `table`, its closing comments, then each sub-table under its
/// own header.
fn toml_table(out: &mut String, table: &Table, path: &[&str]) {
    let is_header = |entry: &Entry| match &entry.value.node {
        Value::Table(inner) => is_toml_header(path.len(), inner),
        _ => false,
    };
    // The first plain entry opens the file or follows its table's header directly.
    for (index, entry) in table
        .entries
        .iter()
        .filter(|entry| !is_header(entry))
        .enumerate()
    {
        if entry.trivia.blank_before && index > 0 {
            out.push('\n');
        }
        write_comments(out, &entry.trivia.comments, "");
        let _ = write!(
            out,
            "{} = {}",
            entry.key.node,
            toml_value(&entry.value.node)
        );
        push_trailing(out, &entry.trivia);
        out.push('\n');
    }
    // The comments that closed a DSL block follow the table's own lines directly, with no
    // blank line, which is how the reader tells them from those above the next header.
    if !path.is_empty() {
        write_closing_comments(out, &table.trailing_comments, "");
    }
    for entry in table.entries.iter().filter(|entry| is_header(entry)) {
        let Value::Table(inner) = &entry.value.node else {
            continue;
        };
        // The DSL has no way to write a named group without items, such as a `[use]` alone,
        // which means nothing: neither syntax writes it.
        if path.is_empty() && is_named(&entry.key.node) && inner.entries.is_empty() {
            continue;
        }
        let mut inner_path = path.to_vec();
        inner_path.push(&entry.key.node);
        toml_section(out, entry, inner, &inner_path);
    }
}

/// One table under its `[header]`. A table holding only other tables needs no header of its
/// own, unless a comment or a named group's first item has to go there.
fn toml_section(out: &mut String, entry: &Entry, inner: &Table, path: &[&str]) {
    let has_plain = inner.entries.iter().any(|child| match &child.value.node {
        Value::Table(table) => !is_toml_header(path.len(), table),
        _ => true,
    });
    let group = path.len() == 1 && is_named(path[0]);
    // A named group's first item is written first under the group's header, and the
    // comments above it go above the header: the reader gives them back to the item.
    let lifted = if group && has_plain {
        inner
            .entries
            .first()
            .map(|first| first.trivia.comments.as_slice())
    } else {
        None
    };
    let needs_header = has_plain
        || inner.entries.is_empty()
        || !inner.trailing_comments.is_empty()
        || !entry.trivia.comments.is_empty()
        || entry.trivia.trailing.is_some();
    let comments = lifted.unwrap_or(&entry.trivia.comments);
    if !out.is_empty() && (needs_header || !comments.is_empty()) {
        out.push('\n');
    }
    write_comments(out, &entry.trivia.comments, "");
    if let Some(lifted) = lifted {
        write_comments(out, lifted, "");
    }
    if needs_header {
        let _ = write!(out, "[{}]", path.join("."));
        push_trailing(out, &entry.trivia);
        out.push('\n');
    }
    if lifted.is_some() {
        let mut rest = inner.clone();
        rest.entries[0].trivia.comments.clear();
        rest.entries[0].trivia.blank_before = false;
        toml_table(out, &rest, path);
    } else {
        toml_table(out, inner, path);
    }
}

fn toml_value(value: &Value) -> String {
    match value {
        Value::Number(Number { value, unit: None }) => float_text(*value),
        Value::Number(number) => toml_string(&number_text(number)),
        Value::List(list) if list.unit.is_some() => toml_string(&list_text(list, dsl_value)),
        Value::List(list) => list_text(list, toml_value),
        Value::Str(text) => toml_string(text),
        Value::Name(name) => toml_string(name),
        Value::Bool(flag) => flag.to_string(),
        Value::Table(table) => {
            let parts: Vec<String> = table
                .entries
                .iter()
                .map(|entry| format!("{} = {}", entry.key.node, toml_value(&entry.value.node)))
                .collect();
            if parts.is_empty() {
                "{}".to_string()
            } else {
                format!("{{ {} }}", parts.join(", "))
            }
        }
        Value::Error => "\"?\"".to_string(),
    }
}

fn toml_string(text: &str) -> String {
    quoted(text, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn float_text_reads_back_exactly() {
        for value in [
            0.0,
            7.0,
            -3.0,
            0.1,
            1e-6,
            2.5e-3,
            1e300,
            -0.25,
            123456.789,
            1.0 / 3.0,
            5e-324,
        ] {
            let text = float_text(value);
            assert_eq!(text.parse::<f64>().unwrap(), value, "{text}");
        }
        assert_eq!(float_text(7.0), "7");
        assert_eq!(float_text(1e-6), "1e-6");
        assert_eq!(float_text(1e-4), "1e-4");
        assert_eq!(float_text(0.002), "2e-3");
        assert_eq!(float_text(0.1), "0.1");
    }

    #[test]
    fn negative_zero_keeps_its_sign_in_both_syntaxes() {
        assert_eq!(float_text(-0.0), "-0.0");
        assert_eq!(float_text(0.0), "0");
        for syntax in [crate::Syntax::Dsl, crate::Syntax::Toml] {
            let source = match syntax {
                crate::Syntax::Dsl => "controller { q_reg = -0.0 }\n",
                crate::Syntax::Toml => "[controller]\nq_reg = -0.0\n",
            };
            let parsed = crate::parse(source, syntax);
            assert!(!parsed.has_errors(), "{:?}", parsed.diagnostics);
            for target in [crate::Syntax::Dsl, crate::Syntax::Toml] {
                let printed = crate::format(&parsed.ast, target);
                let again = crate::parse(&printed, target);
                let q_reg = &again.ast.table("controller").unwrap().get("q_reg").unwrap();
                let Value::Number(number) = &q_reg.value.node else {
                    panic!("{printed}")
                };
                assert!(number.value.is_sign_negative(), "{printed}");
            }
        }
    }

    #[test]
    fn comments_of_named_items_and_headers_stay_on_their_line() {
        let source = "frame start { from = columns } # the start\n\nmodel {\n  k = 7\n  semi_tied { b0 = 0.1 } # B\n}\n";
        let parsed = crate::parse(source, crate::Syntax::Dsl);
        assert!(!parsed.has_errors(), "{:?}", parsed.diagnostics);
        assert_eq!(crate::format(&parsed.ast, crate::Syntax::Dsl), source);
        let toml = crate::format(&parsed.ast, crate::Syntax::Toml);
        assert!(toml.contains("[frame.start] # the start\n"), "{toml}");
        assert!(toml.contains("[model.semi_tied] # B\n"), "{toml}");
        let back = crate::parse(&toml, crate::Syntax::Toml);
        assert_eq!(crate::format(&back.ast, crate::Syntax::Dsl), source);
    }

    #[test]
    fn closing_comments_of_a_block_stay_in_it_through_toml() {
        let source =
            "model {\n  k = 7\n  # seed = 1\n}\n\n# the controller\ncontroller {\n  r = 9\n}\n";
        let parsed = crate::parse(source, crate::Syntax::Dsl);
        assert_eq!(crate::format(&parsed.ast, crate::Syntax::Dsl), source);
        let toml = crate::format(&parsed.ast, crate::Syntax::Toml);
        assert_eq!(
            toml,
            "[model]\nk = 7\n# seed = 1\n\n# the controller\n[controller]\nr = 9\n"
        );
        let back = crate::parse(&toml, crate::Syntax::Toml);
        assert_eq!(crate::format(&back.ast, crate::Syntax::Dsl), source);
    }

    #[test]
    fn a_deep_table_with_comments_gets_a_header() {
        let source =
            "controller {\n  limits {\n    position {\n      min = 0 m # floor\n    }\n  }\n}\n";
        let parsed = crate::parse(source, crate::Syntax::Dsl);
        assert!(!parsed.has_errors(), "{:?}", parsed.diagnostics);
        let toml = crate::format(&parsed.ast, crate::Syntax::Toml);
        assert!(
            toml.contains("[controller.limits.position]\nmin = \"0 m\" # floor\n"),
            "{toml}"
        );
        let back = crate::parse(&toml, crate::Syntax::Toml);
        assert_eq!(crate::format(&back.ast, crate::Syntax::Dsl), source);
    }

    #[test]
    fn strings_escape_for_each_syntax() {
        assert_eq!(dsl_string("a\"b\\c"), r#""a\"b\\c""#);
        assert_eq!(toml_string("a\u{1}"), r#""a\u0001""#);
    }
}
