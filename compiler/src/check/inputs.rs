//! Inputs and clocks: the blocks a regression conditions on, and those read from no column.
//! Also the checks that tie the temporal model, the reproduction and the inputs together.

use taskc_lang::{Entry, Span, Table, Value};

use crate::check::values::Checker;
use crate::errors::SemanticError;
use crate::task::{Block, Controller, Model, Reproduce, Space, Temporal};

/// The root's `input = [...]`: distinct `R1` blocks of the state, not all of them, in a
/// task without derivatives. Returns the names in layout order and where they are written.
pub(crate) fn check(
    checker: &mut Checker<'_>,
    ast: &Table,
    blocks: Option<&[Block]>,
    derivatives: usize,
) -> Option<(Vec<String>, Option<Span>)> {
    let Some(entry) = ast.get("input") else {
        return Some((Vec::new(), None));
    };
    let blocks = blocks?;
    let names = names(entry)?;
    let mut ok = true;
    let mut inputs = Vec::new();
    for (name, span) in &names {
        let Some(block) = blocks.iter().find(|block| &block.name == name) else {
            let known: Vec<String> = blocks.iter().map(|block| block.name.clone()).collect();
            checker.report(SemanticError::UnknownName {
                span: *span,
                what: "state block",
                name: name.clone(),
                suggestion: taskc_lang::errors::suggest(name, known.iter().map(String::as_str)),
                known,
            });
            ok = false;
            continue;
        };
        let problem = if block.space != Space::Euclidean(1) {
            Some((
                format!("`{name}` is {}, and an input is a time-like R1 block", String::from(block.space)),
                "declare the input as its own block, e.g. `state { time = R1, position = R2 }` with `input = [time]`".to_string(),
            ))
        } else if inputs.contains(name) {
            Some((
                format!("`{name}` is listed twice"),
                "list it once".to_string(),
            ))
        } else if derivatives > 0 {
            Some((
                "inputs need `derivatives = 0`: the rate of a time-like input is 1, not a quantity to learn".to_string(),
                "add `derivatives = 0` (a regression gives positions; `gmr_lqt` and `lqt` find the velocities)".to_string(),
            ))
        } else {
            None
        };
        match problem {
            Some((reason, help)) => {
                checker.report(SemanticError::BadInput {
                    span: *span,
                    reason,
                    help,
                });
                ok = false;
            }
            None => inputs.push(name.clone()),
        }
    }
    if ok && inputs.len() == blocks.len() {
        checker.report(SemanticError::BadInput {
            span: entry.value.span,
            reason: "every block is an input, and nothing is left to reproduce".to_string(),
            help: "an input is what the motion depends on (time); add the blocks to reproduce"
                .to_string(),
        });
        return None;
    }
    let ordered = blocks
        .iter()
        .filter(|block| inputs.contains(&block.name))
        .map(|block| block.name.clone())
        .collect();
    ok.then_some((ordered, Some(entry.key.span)))
}

/// `demos { clock = [...] }`: inputs read from no column, whose row k is `k dt`.
pub(crate) fn apply_clocks(
    checker: &mut Checker<'_>,
    demos: &Table,
    blocks: &mut [Block],
    inputs: &[String],
) {
    let Some(entry) = demos.get("clock") else {
        return;
    };
    let Some(names) = names(entry) else {
        return;
    };
    let written = demos.table("columns");
    for (name, span) in names {
        if !inputs.contains(&name) {
            checker.report(SemanticError::BadInput {
                span,
                reason: format!("`{name}` is a clock, and a clock is an input"),
                help: format!("add it to the inputs: `input = [{name}]`"),
            });
            continue;
        }
        if let Some(column) = written.and_then(|columns| columns.get(&name)) {
            checker.report(SemanticError::Conflict {
                first: span,
                second: column.key.span,
                first_key: format!("clock = [{name}]"),
                second_key: format!("columns {{ {name} = ... }}"),
            });
            continue;
        }
        if let Some(block) = blocks.iter_mut().find(|block| block.name == name) {
            block.clock = true;
            block.columns.clear();
        }
    }
}

/// The reproduction fits the task: a regression needs inputs, and `reproduce = lqt` a
/// temporal model to plan with.
pub(crate) fn check_reproduction(
    checker: &mut Checker<'_>,
    ast: &Table,
    inputs: &[String],
    model: &Model,
    controller: &Controller,
) -> bool {
    let reproduce_span = ast
        .table("controller")
        .and_then(|c| c.get("reproduce"))
        .map(|entry| entry.value.span);
    let temporal_span = ast
        .table("model")
        .and_then(|m| m.get("temporal"))
        .map(|entry| entry.value.span);
    let reproduce = controller.reproduce.unwrap_or_default();
    let temporal = model.temporal.unwrap_or_default();
    if reproduce != Reproduce::Lqt && inputs.is_empty() {
        checker.report(SemanticError::Reproduction {
            span: reproduce_span.unwrap_or_default(),
            reason: format!(
                "`reproduce = {}` regresses the outputs on the task's inputs, and the task has none",
                reproduce.name()
            ),
            help: "declare the input the motion is a function of, e.g. `state { time = R1, ... }`, `input = [time]` and `demos { clock = [time] }`; or use `reproduce = lqt`".to_string(),
        });
        return false;
    }
    if reproduce == Reproduce::Lqt && temporal == Temporal::None {
        checker.report(SemanticError::Reproduction {
            span: reproduce_span.or(temporal_span).unwrap_or_default(),
            reason: "`reproduce = lqt` tracks the state sequence a temporal model plans, and `temporal = none` has none".to_string(),
            help: "use `reproduce = gmr` or `reproduce = gmr_lqt` in `controller`, or `temporal = hsmm`".to_string(),
        });
        return false;
    }
    true
}

/// The names of a list of names, with their spans.
fn names(entry: &Entry) -> Option<Vec<(String, Span)>> {
    let Value::List(list) = &entry.value.node else {
        return None;
    };
    Some(
        list.items
            .iter()
            .filter_map(|item| match &item.node {
                Value::Name(name) | Value::Str(name) => Some((name.clone(), item.span)),
                _ => None,
            })
            .collect(),
    )
}
