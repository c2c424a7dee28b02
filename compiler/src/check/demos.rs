//! Where the demonstrations are and how they are split.

use taskc_lang::{Entry, Table, Value};

use crate::check::Place;
use crate::check::values::{Checker, Dim};
use crate::errors::SemanticError;
use crate::task::{Demos, Index};

/// The most demonstrations a task may number.
pub const MAX_DEMOS: u64 = 10_000;

pub(crate) fn check(checker: &mut Checker<'_>, ast: &Table, root: Place<'_>) -> Option<Demos> {
    let entry = checker.required(ast, "demos", root, "demos { files = \"demos/*.csv\" }")?;
    let Value::Table(table) = &entry.value.node else {
        return None;
    };
    let place = Place {
        span: entry.key.span,
        within: "`demos`",
        recovered: table.recovered,
    };
    let files = checker.required(table, "files", place, "files = \"demos/*.csv\"");
    let files = files.and_then(|entry| {
        let pattern = checker.string(entry)?;
        if pattern.trim().is_empty() {
            checker.report(SemanticError::OutOfRange {
                span: entry.value.span,
                key: "files".to_string(),
                value: "empty".to_string(),
                range: "a file pattern".to_string(),
                help: Some("write a pattern such as `\"demos/demo_*.csv\"`".to_string()),
            });
            return None;
        }
        Some((pattern.to_string(), entry.value.span))
    });
    let train = match table.get("train") {
        Some(entry) => indices(checker, entry, true).map(Some),
        None => Some(None),
    };
    let test = match table.get("test") {
        Some(entry) => indices(checker, entry, false),
        None => Some(Vec::new()),
    };
    let (train, test) = (train?, test?);
    let mut ok = true;
    if let Some(train) = &train {
        // A map, so that long lists are compared in linear time.
        let in_test: std::collections::HashMap<usize, &Index> =
            test.iter().map(|index| (index.number, index)).collect();
        for index in train {
            if let Some(other) = in_test.get(&index.number) {
                checker.report(SemanticError::ListedTwice {
                    first: index.span,
                    second: other.span,
                    index: index.number as u64,
                    first_list: "train",
                    second_list: "test",
                });
                ok = false;
            }
        }
    }
    let (files, files_span) = files?;
    ok.then_some(Demos {
        files,
        files_span,
        train,
        test,
    })
}

/// A list of distinct demonstration numbers.
fn indices(checker: &mut Checker<'_>, entry: &Entry, non_empty: bool) -> Option<Vec<Index>> {
    let Value::List(list) = &entry.value.node else {
        return None;
    };
    if non_empty && list.items.is_empty() {
        checker.report(SemanticError::WrongLength {
            span: entry.value.span,
            key: entry.key.node.clone(),
            expected: "at least one demonstration".to_string(),
            found: "an empty list".to_string(),
        });
        return None;
    }
    let list_name = if entry.key.node == "train" {
        "train"
    } else {
        "test"
    };
    let mut out: Vec<Index> = Vec::with_capacity(list.items.len());
    let mut seen: std::collections::HashMap<usize, taskc_lang::Span> =
        std::collections::HashMap::with_capacity(list.items.len());
    let mut ok = true;
    for item in &list.items {
        let item_entry = Entry {
            key: entry.key.clone(),
            value: item.clone(),
            trivia: Default::default(),
        };
        let Some(number) = checker.count(&item_entry, Dim::Plain, 1, MAX_DEMOS) else {
            ok = false;
            continue;
        };
        let index = Index {
            number: number as usize,
            span: item.span,
        };
        if let Some(&first) = seen.get(&index.number) {
            checker.report(SemanticError::ListedTwice {
                first,
                second: index.span,
                index: number,
                first_list: list_name,
                second_list: list_name,
            });
            ok = false;
            continue;
        }
        seen.insert(index.number, index.span);
        out.push(index);
    }
    ok.then_some(out)
}
