//! The state layout: blocks, their spaces, and the demonstration columns they are read from.

use taskc_lang::errors::suggest;
use taskc_lang::{Entry, Table, Value};
use taskc_runtime::caps;

use crate::check::Place;
use crate::check::values::Checker;
use crate::errors::SemanticError;
use crate::task::{Block, Column, Space};

const SPACES: &[&str] = &["R1", "R2", "R3", "R4", "R6", "R7", "quat"];

pub(crate) fn check(
    checker: &mut Checker<'_>,
    ast: &Table,
    root: Place<'_>,
    derivatives: usize,
) -> Option<Vec<Block>> {
    let entry = checker.required(ast, "state", root, "state { position = R3 }")?;
    let Value::Table(state) = &entry.value.node else {
        return None;
    };
    if state.entries.is_empty() {
        checker.report(SemanticError::Missing {
            span: entry.key.span,
            what: "at least one block".to_string(),
            within: "`state`".to_string(),
            example: "state { position = R3 }",
        });
        return None;
    }
    let mut blocks = Vec::with_capacity(state.entries.len());
    let mut ok = true;
    for block in &state.entries {
        match space(checker, block) {
            Some(space) => blocks.push(Block {
                name: block.key.node.clone(),
                space,
                span: block.key.span,
                columns: default_columns(&block.key.node, space),
                rate_columns: None,
                clock: false,
            }),
            None => ok = false,
        }
    }
    if !ok {
        return None;
    }
    let dimension = blocks.iter().map(|block| block.space.dim()).sum::<usize>() * (derivatives + 1);
    if dimension > caps::MAX_DIM {
        checker.report(SemanticError::OutOfRange {
            span: entry.key.span,
            key: "state".to_string(),
            value: format!("{dimension}-dimensional"),
            range: format!("at most {max_dim}-dimensional", max_dim = caps::MAX_DIM),
            help: Some("split the skill, or model fewer coordinates".to_string()),
        });
        return None;
    }
    Some(blocks)
}

fn space(checker: &mut Checker<'_>, block: &Entry) -> Option<Space> {
    let written = checker.name(block)?;
    if written == "quat" {
        return Some(Space::Quaternion);
    }
    if let Some(digits) = written.strip_prefix('R')
        && !digits.is_empty()
        && digits.bytes().all(|byte| byte.is_ascii_digit())
    {
        let dim: usize = digits.parse().unwrap_or(usize::MAX);
        if (1..=caps::MAX_BLOCK_DIM).contains(&dim) {
            return Some(Space::Euclidean(dim));
        }
        checker.report(SemanticError::OutOfRange {
            span: block.value.span,
            key: block.key.node.clone(),
            value: format!("`{written}`"),
            range: format!(
                "`R1` to `R{max_block_dim}`",
                max_block_dim = caps::MAX_BLOCK_DIM
            ),
            help: None,
        });
        return None;
    }
    let suggestion = suggest(written, SPACES.iter().copied());
    checker.report(SemanticError::UnknownSpace {
        span: block.value.span,
        written: written.to_string(),
        suggestion,
    });
    None
}

/// The suffixes of a block's coordinates: `x y z` up to three, `1 .. n` beyond, `w x y z`
/// for a quaternion. A one-coordinate block is its own column.
pub fn coordinate_names(space: Space) -> Vec<String> {
    match space {
        Space::Quaternion => ["w", "x", "y", "z"].map(String::from).to_vec(),
        Space::Euclidean(1) => vec![String::new()],
        Space::Euclidean(n) if n <= 3 => {
            ["x", "y", "z"][..n].iter().map(|s| s.to_string()).collect()
        }
        Space::Euclidean(n) => (1..=n).map(|i| i.to_string()).collect(),
    }
}

/// `position.x`, `orientation.w`, `time`, `joints.1`, ...
pub fn default_columns(block: &str, space: Space) -> Vec<Column> {
    coordinate_names(space)
        .into_iter()
        .map(|suffix| Column {
            name: if suffix.is_empty() {
                block.to_string()
            } else {
                format!("{block}.{suffix}")
            },
            span: None,
        })
        .collect()
}

/// Applies `demos.columns` and `demos.rate_columns` to the blocks.
pub(crate) fn apply_columns(checker: &mut Checker<'_>, demos: &Table, blocks: &mut [Block]) {
    for (key, rates) in [("columns", false), ("rate_columns", true)] {
        let Some(mapping) = demos.table(key) else {
            continue;
        };
        for entry in &mapping.entries {
            let Some(block) = find_block(checker, blocks, entry) else {
                continue;
            };
            let Value::List(list) = &entry.value.node else {
                continue;
            };
            let expected = block.space.dim();
            if list.items.len() != expected {
                checker.report(SemanticError::WrongLength {
                    span: entry.value.span,
                    key: entry.key.node.clone(),
                    expected: format!("{expected} column names, one per coordinate of the block"),
                    found: format!("a list of {}", list.items.len()),
                });
                continue;
            }
            let columns: Vec<Column> = list
                .items
                .iter()
                .filter_map(|item| match &item.node {
                    Value::Name(name) | Value::Str(name) => Some(Column {
                        name: name.clone(),
                        span: Some(item.span),
                    }),
                    _ => None,
                })
                .collect();
            if columns.len() != expected {
                continue;
            }
            if rates {
                block.rate_columns = Some(columns);
            } else {
                block.columns = columns;
            }
        }
    }
}

/// The block an entry of a per-block table names, reporting an unknown one.
pub(crate) fn find_block<'b>(
    checker: &mut Checker<'_>,
    blocks: &'b mut [Block],
    entry: &Entry,
) -> Option<&'b mut Block> {
    let name = &entry.key.node;
    match blocks.iter().position(|block| block.name == *name) {
        Some(index) => Some(&mut blocks[index]),
        None => {
            report_unknown_block(checker, blocks, entry);
            None
        }
    }
}

pub(crate) fn report_unknown_block(checker: &mut Checker<'_>, blocks: &[Block], entry: &Entry) {
    let known: Vec<String> = blocks.iter().map(|block| block.name.clone()).collect();
    let suggestion = suggest(&entry.key.node, known.iter().map(String::as_str));
    checker.report(SemanticError::UnknownName {
        span: entry.key.span,
        what: "state block",
        name: entry.key.node.clone(),
        suggestion,
        known,
    });
}
