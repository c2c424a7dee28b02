//! The two surface syntaxes agree, the formatter is canonical, and no input crashes the
//! parser or the checker.

use std::path::Path;

use proptest::prelude::*;
use taskc_compiler::{MemoryLoader, check_path, compile_path};
use taskc_lang::dsl::lexer::{Tok, lex};
use taskc_lang::{Syntax, Table, Value, format, parse};

const BUNDLED: &[&str] = &["tasks/valve", "tasks/pick_place"];

fn read(path: &str) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|error| panic!("{path}: {error}"))
}

fn parse_clean(source: &str, syntax: Syntax) -> Table {
    let parsed = parse(source, syntax);
    assert!(parsed.diagnostics.is_empty(), "{:#?}", parsed.diagnostics);
    parsed.ast
}

#[test]
fn each_bundled_task_and_its_toml_twin_parse_to_the_same_ast() {
    for stem in BUNDLED {
        let dsl = parse_clean(&read(&format!("{stem}.task")), Syntax::Dsl);
        let toml = parse_clean(&read(&format!("{stem}.toml")), Syntax::Toml);
        assert_eq!(dsl, toml, "{stem}.task and {stem}.toml differ");
    }
}

#[test]
fn bundled_files_are_formatted_and_formatting_is_idempotent() {
    let library = [("tasks/robots/baxter.task".to_string(), Syntax::Dsl)];
    let twins = MUTATED
        .iter()
        .map(|(path, syntax)| (path.to_string(), *syntax));
    for (path, syntax) in twins.chain(library) {
        let source = read(&path);
        let once = format(&parse_clean(&source, syntax), syntax);
        assert_eq!(once, source, "{path} is not in canonical form");
        let twice = format(&parse_clean(&once, syntax), syntax);
        assert_eq!(twice, once, "formatting {path} twice changes it");
    }
}

#[test]
fn converting_to_the_other_syntax_and_back_keeps_the_ast_and_the_comments() {
    for stem in BUNDLED {
        let source = read(&format!("{stem}.task"));
        let ast = parse_clean(&source, Syntax::Dsl);
        let as_toml = format(&ast, Syntax::Toml);
        let from_toml = parse_clean(&as_toml, Syntax::Toml);
        assert_eq!(from_toml, ast, "{stem}: .task -> .toml changes the AST");
        let back = format(&from_toml, Syntax::Dsl);
        assert_eq!(
            parse_clean(&back, Syntax::Dsl),
            ast,
            "{stem}: .toml -> .task changes the AST"
        );
        for line in source
            .lines()
            .filter(|line| line.trim_start().starts_with('#'))
        {
            assert!(
                as_toml.contains(line.trim()),
                "{stem}: comment lost in TOML: {line}"
            );
        }
    }
}

#[test]
fn spans_point_at_what_they_describe_in_both_syntaxes() {
    for (path, syntax, expected) in [
        ("tasks/valve.task", Syntax::Dsl, "0.1 s"),
        ("tasks/valve.toml", Syntax::Toml, "0.1 s"),
    ] {
        let source = read(path);
        let ast = parse_clean(&source, syntax);
        let dt = ast.get("dt").unwrap();
        assert_eq!(&source[dt.key.span.range()], "dt");
        assert_eq!(&source[dt.value.span.range()], expected, "{path}");
    }
}

#[test]
fn negative_zero_keeps_its_sign_through_fmt_and_conversion() {
    let source = read("tasks/valve_sim.task");
    assert!(source.contains("q_reg = 2e-5"), "the task's q_reg changed");
    let text = source.replace("q_reg = 2e-5", "q_reg = -0.0");
    let ast = parse_clean(&text, Syntax::Dsl);
    let original = plan_of("tasks/valve_sim.task", &text).expect("compiles");
    assert!(original.1.contains("-0.0"), "{}", original.1);
    let formatted = format(&ast, Syntax::Dsl);
    assert_eq!(
        plan_of("tasks/valve_sim.task", &formatted).as_ref(),
        Some(&original)
    );
    let converted = format(&ast, Syntax::Toml);
    assert!(converted.contains("q_reg = -0.0\n"), "{converted}");
    assert_eq!(
        plan_of("tasks/valve_sim.toml", &converted).as_ref(),
        Some(&original)
    );
}

#[test]
fn one_rule_for_byte_order_marks_and_line_separators_in_both_syntaxes() {
    for (path, syntax) in MUTATED {
        let source = read(path);
        let with_bom = format!("\u{FEFF}{source}");
        let ast = parse_clean(&with_bom, *syntax);
        assert_eq!(
            format(&ast, *syntax),
            source,
            "{path}: the mark is not written back"
        );
        for separator in ['\u{85}', '\u{2028}', '\u{2029}'] {
            let text = source.replacen('\n', &format!(" # a{separator}b\n"), 1);
            let parsed = parse(&text, *syntax);
            let codes: Vec<&str> = parsed.diagnostics.iter().map(|d| d.code).collect();
            assert!(codes.contains(&"E0001"), "{path} {separator:?}: {codes:?}");
        }
    }
}

#[test]
fn the_comment_after_a_named_item_survives_both_ways() {
    let source = read("tasks/valve.task").replace(
        "frame valve_start { from = columns }",
        "frame valve_start { from = columns } # the start",
    );
    let ast = parse_clean(&source, Syntax::Dsl);
    assert_eq!(format(&ast, Syntax::Dsl), source);
    let toml = format(&ast, Syntax::Toml);
    assert!(toml.contains("[frame.valve_start] # the start\n"), "{toml}");
    assert_eq!(
        format(&parse_clean(&toml, Syntax::Toml), Syntax::Dsl),
        source
    );
}

/// Checks a text as a task file in memory; it must not panic, whatever it is.
fn check_text(text: &str, syntax: Syntax) {
    let name = format!("fuzz.{}", syntax.extension());
    let loader = MemoryLoader::default()
        .with(&name, text)
        .with("robots/baxter.task", read("tasks/robots/baxter.task"));
    let compilation = check_path(Path::new(&name), &loader).expect("in memory");
    for item in &compilation.diagnostics {
        // Rendering must not panic either, whatever the spans.
        let file = compilation.file(item.file);
        let _ = taskc_lang::render(
            &item.diagnostic,
            "fuzz",
            &file.text,
            taskc_lang::RenderStyle::Plain,
        );
    }
}

/// A formatted clean file reads back to the same AST, in both syntaxes.
fn round_trips(text: &str, syntax: Syntax) -> Result<(), TestCaseError> {
    let parsed = parse(text, syntax);
    if parsed.has_errors() {
        return Ok(());
    }
    for target in [Syntax::Dsl, Syntax::Toml] {
        let printed = format(&parsed.ast, target);
        let again = parse(&printed, target);
        prop_assert!(
            !again.has_errors(),
            "printed text has errors: {:?}\n{printed}",
            again.diagnostics
        );
        prop_assert_eq!(&again.ast, &parsed.ast, "{}", printed);
    }
    Ok(())
}

#[derive(Clone, Debug)]
enum Mutation {
    Delete { at: usize, len: usize },
    Insert { at: usize, text: String },
    Truncate { at: usize },
    DuplicateLine { line: usize },
    SwapLines { first: usize, second: usize },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let fragment = prop_oneof![
        Just("{".to_string()),
        Just("}".to_string()),
        Just("[".to_string()),
        Just("]".to_string()),
        Just("\"".to_string()),
        Just("=".to_string()),
        Just(" m".to_string()),
        Just(" deg/s^2".to_string()),
        Just("\n".to_string()),
        Just("#".to_string()),
        Just("frame x { from = pose }\n".to_string()),
        Just("[[x]]\n".to_string()),
        Just("# note\n".to_string()),
        Just(" # note".to_string()),
        Just("\n\n".to_string()),
        Just("-0.0".to_string()),
        "[a-z_]{1,8}",
        "-?[0-9]{1,4}(\\.[0-9]{1,3})?(e-?[0-9])?",
        any::<char>().prop_map(|c| c.to_string()),
    ];
    prop_oneof![
        (any::<usize>(), 1..20usize).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (any::<usize>(), fragment).prop_map(|(at, text)| Mutation::Insert { at, text }),
        any::<usize>().prop_map(|at| Mutation::Truncate { at }),
        any::<usize>().prop_map(|line| Mutation::DuplicateLine { line }),
        (any::<usize>(), any::<usize>())
            .prop_map(|(first, second)| Mutation::SwapLines { first, second }),
    ]
}

fn char_boundary(text: &str, at: usize) -> usize {
    let mut at = at % (text.len() + 1);
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    at
}

fn apply(text: &str, mutation: &Mutation) -> String {
    match mutation {
        Mutation::Delete { at, len } => {
            let start = char_boundary(text, *at);
            let end = char_boundary(text, (start + len).min(text.len()));
            format!("{}{}", &text[..start], &text[end.max(start)..])
        }
        Mutation::Insert { at, text: inserted } => {
            let at = char_boundary(text, *at);
            format!("{}{inserted}{}", &text[..at], &text[at..])
        }
        Mutation::Truncate { at } => text[..char_boundary(text, *at)].to_string(),
        Mutation::DuplicateLine { line } => {
            let mut lines: Vec<&str> = text.lines().collect();
            if !lines.is_empty() {
                let index = line % lines.len();
                lines.insert(index, lines[index]);
            }
            lines.join("\n")
        }
        Mutation::SwapLines { first, second } => {
            let mut lines: Vec<&str> = text.lines().collect();
            if !lines.is_empty() {
                let count = lines.len();
                lines.swap(first % count, second % count);
            }
            lines.join("\n")
        }
    }
}

/// The bundled files the mutation tests start from, each with its syntax.
const MUTATED: &[(&str, Syntax)] = &[
    ("tasks/valve.task", Syntax::Dsl),
    ("tasks/valve.toml", Syntax::Toml),
    ("tasks/pick_place.task", Syntax::Dsl),
    ("tasks/pick_place.toml", Syntax::Toml),
    ("tasks/valve_sim.task", Syntax::Dsl),
    ("tasks/valve_sim.toml", Syntax::Toml),
    ("tasks/valve_joints.task", Syntax::Dsl),
    ("tasks/valve_joints.toml", Syntax::Toml),
    ("tasks/tp_affine.task", Syntax::Dsl),
    ("tasks/tp_affine.toml", Syntax::Toml),
    ("tasks/tp_gmr.task", Syntax::Dsl),
    ("tasks/tp_gmr.toml", Syntax::Toml),
];

fn other(syntax: Syntax) -> Syntax {
    match syntax {
        Syntax::Dsl => Syntax::Toml,
        Syntax::Toml => Syntax::Dsl,
    }
}

fn mutated(which: usize, mutations: &[Mutation]) -> (&'static str, Syntax, String) {
    let (path, syntax) = MUTATED[which % MUTATED.len()];
    let mut text = read(path);
    for mutation in mutations {
        text = apply(&text, mutation);
    }
    (path, syntax, text)
}

/// Every comment of a text, found independently of the parsers' trivia: the DSL lexer's
/// comment tokens, or a scan of the TOML text that skips strings.
fn comments_of(text: &str, syntax: Syntax) -> Vec<String> {
    let mut comments = match syntax {
        Syntax::Dsl => lex(text)
            .0
            .into_iter()
            .filter_map(|token| match token.tok {
                Tok::Comment(comment) => Some(comment),
                _ => None,
            })
            .collect(),
        Syntax::Toml => toml_comments(text),
    };
    comments.sort();
    comments
}

fn toml_comments(text: &str) -> Vec<String> {
    let mut comments = Vec::new();
    let mut chars = text.char_indices().peekable();
    while let Some((at, c)) = chars.next() {
        match c {
            '#' => {
                let end = text[at..].find('\n').map_or(text.len(), |len| at + len);
                comments.push(
                    text[at..end]
                        .trim_end_matches([' ', '\t', '\r'])
                        .to_string(),
                );
                while chars.peek().is_some_and(|&(next, _)| next < end) {
                    chars.next();
                }
            }
            '"' | '\'' => {
                let triple = text[at..].starts_with(&c.to_string().repeat(3));
                let close = if triple {
                    c.to_string().repeat(3)
                } else {
                    c.to_string()
                };
                let mut from = at + close.len();
                let end = loop {
                    let Some(found) = text[from..].find(&close) else {
                        break text.len();
                    };
                    let escaped = c == '"'
                        && text[from..from + found]
                            .chars()
                            .rev()
                            .take_while(|&b| b == '\\')
                            .count()
                            % 2
                            == 1;
                    if escaped {
                        from += found + 1;
                    } else {
                        break from + found + close.len();
                    }
                };
                while chars.peek().is_some_and(|&(next, _)| next < end) {
                    chars.next();
                }
            }
            _ => {}
        }
    }
    comments
}

/// The comments of every entry and table, by path: what "attached to the same entry" means.
fn attachments(table: &Table, path: &str, out: &mut Vec<(String, String)>) {
    for comment in table.trailing_comments.iter().filter(|c| !c.is_empty()) {
        out.push((format!("{path} closing"), comment.clone()));
    }
    for entry in &table.entries {
        let here = format!("{path}.{}", entry.key.node);
        for comment in entry.trivia.comments.iter().filter(|c| !c.is_empty()) {
            out.push((format!("{here} above"), comment.clone()));
        }
        if let Some(comment) = &entry.trivia.trailing {
            out.push((format!("{here} after"), comment.clone()));
        }
        if let Value::Table(inner) = &entry.value.node {
            attachments(inner, &here, out);
        }
    }
}

fn attached(table: &Table) -> Vec<(String, String)> {
    let mut out = Vec::new();
    attachments(table, "", &mut out);
    out
}

/// The plan and program a text compiles to at `path`, as JSON, which keeps `-0.0`.
fn plan_of(path: &str, text: &str) -> Option<(String, String)> {
    let loader = MemoryLoader::default()
        .with(path, text)
        .with("tasks/robots/baxter.task", read("tasks/robots/baxter.task"));
    let compiled = compile_path(Path::new(path), &loader).expect("in memory");
    let lowered = compiled.lowered?;
    Some((
        serde_json::to_string(&lowered.plan).unwrap(),
        serde_json::to_string(&lowered.program).unwrap(),
    ))
}

fn twin_path(path: &str, syntax: Syntax) -> String {
    let stem = path.rsplit_once('.').map_or(path, |(stem, _)| stem);
    format!("{stem}.{}", syntax.extension())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn comments_in_comments_out(
        which in 0..MUTATED.len(),
        mutations in proptest::collection::vec(mutation(), 1..4),
    ) {
        let (_, syntax, text) = mutated(which, &mutations);
        let parsed = parse(&text, syntax);
        if parsed.has_errors() {
            return Ok(());
        }
        let written = comments_of(&text, syntax);
        let expected = attached(&parsed.ast);
        for target in [syntax, other(syntax)] {
            let printed = format(&parsed.ast, target);
            prop_assert_eq!(&comments_of(&printed, target), &written, "{}\n---\n{}", text, printed);
            let again = parse(&printed, target);
            prop_assert!(!again.has_errors(), "{:?}\n{}", again.diagnostics, printed);
            prop_assert_eq!(&attached(&again.ast), &expected, "{}", printed);
        }
    }

    #[test]
    fn fmt_is_idempotent_and_conversion_is_stable(
        which in 0..MUTATED.len(),
        mutations in proptest::collection::vec(mutation(), 1..4),
    ) {
        let (_, syntax, text) = mutated(which, &mutations);
        let parsed = parse(&text, syntax);
        if parsed.has_errors() {
            return Ok(());
        }
        let formatted = format(&parsed.ast, syntax);
        let reparsed = parse(&formatted, syntax);
        prop_assert!(!reparsed.has_errors(), "{:?}\n{}", reparsed.diagnostics, formatted);
        prop_assert_eq!(&format(&reparsed.ast, syntax), &formatted, "fmt is not idempotent");
        // A `.task` file goes to TOML and back to what fmt makes of it. A `.toml` file is
        // held to the same once in the DSL: TOML writes plain entries before the groups the
        // DSL puts first, so blank lines between them may settle on the first conversion.
        let task = match syntax {
            Syntax::Dsl => formatted,
            Syntax::Toml => format(&parsed.ast, Syntax::Dsl),
        };
        let task_ast = parse(&task, Syntax::Dsl);
        prop_assert!(!task_ast.has_errors(), "{:?}\n{}", task_ast.diagnostics, task);
        let converted = format(&task_ast.ast, Syntax::Toml);
        let from_toml = parse(&converted, Syntax::Toml);
        prop_assert!(!from_toml.has_errors(), "{:?}\n{}", from_toml.diagnostics, converted);
        prop_assert_eq!(
            &format(&from_toml.ast, Syntax::Dsl),
            &task,
            "converting and back differs from fmt:\n{}",
            converted
        );
    }
}

proptest! {
    // Each case reads the demonstrations three times: fewer cases.
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn formatted_and_converted_files_compile_to_the_same_plan(
        which in 0..MUTATED.len(),
        mutations in proptest::collection::vec(mutation(), 1..3),
    ) {
        let (path, syntax, text) = mutated(which, &mutations);
        let parsed = parse(&text, syntax);
        if parsed.has_errors() {
            return Ok(());
        }
        let original = plan_of(path, &text);
        let formatted = plan_of(path, &format(&parsed.ast, syntax));
        let converted = plan_of(
            &twin_path(path, other(syntax)),
            &format(&parsed.ast, other(syntax)),
        );
        prop_assert_eq!(&formatted, &original, "fmt changes the plan");
        prop_assert_eq!(&converted, &original, "conversion changes the plan");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn random_text_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        check_text(&text, Syntax::Dsl);
        check_text(&text, Syntax::Toml);
    }

    #[test]
    fn mutated_bundled_files_never_panic_and_clean_ones_round_trip(
        which in 0..4usize,
        mutations in proptest::collection::vec(mutation(), 1..4),
    ) {
        let (path, syntax) = [
            ("tasks/valve.task", Syntax::Dsl),
            ("tasks/valve.toml", Syntax::Toml),
            ("tasks/pick_place.task", Syntax::Dsl),
            ("tasks/pick_place.toml", Syntax::Toml),
        ][which];
        let mut text = read(path);
        for mutation in &mutations {
            text = apply(&text, mutation);
        }
        check_text(&text, syntax);
        round_trips(&text, syntax)?;
    }
}
