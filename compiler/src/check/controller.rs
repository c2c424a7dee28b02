//! The controller section: horizon, weights, solver, limits.

use taskc_lang::{Entry, Span, Value};

use crate::check::layout::report_unknown_block;
use crate::check::values::{Checker, Dim, Len};
use crate::errors::SemanticError;
use crate::task::{Block, ControlWeight, Controller, Limit, LimitTarget, Reproduce, Solver, Space};
use crate::units::{Family, Kind, kind};

const VALUE_KINDS: &[Kind] = &[Kind::Length, Kind::Angle];
const RATE_KINDS: &[Kind] = &[Kind::LinearVelocity, Kind::AngularVelocity];
const CONTROL_KINDS: &[Kind] = &[Kind::LinearAcceleration, Kind::AngularAcceleration];

pub(crate) fn check(
    checker: &mut Checker<'_>,
    entry: &Entry,
    dt: Option<f64>,
    blocks: Option<&[Block]>,
) -> Option<Controller> {
    let Value::Table(table) = &entry.value.node else {
        return None;
    };
    let mut ok = true;
    let section = Some(table);
    let horizon = match dt {
        Some(dt) => checker.optional(section, "horizon", &mut ok, |c, e| {
            let steps = c.count(
                e,
                Dim::Duration { dt },
                2,
                taskc_runtime::caps::MAX_STEPS as u64,
            )?;
            Some((steps as usize, e.value.span))
        }),
        None => None,
    };
    let r = match table.get("r") {
        Some(entry) => {
            let weight = control_weight(checker, entry, blocks);
            ok &= weight.is_some();
            weight
        }
        None => None,
    };
    let q_reg = checker.optional(section, "q_reg", &mut ok, |c, e| {
        c.scalar_in(e, Dim::Plain, 0.0, f64::INFINITY)
    });
    let solver = checker.optional(section, "solver", &mut ok, |c, e| match c.name(e)? {
        "batch" => Some(Solver::Batch),
        "qp" => Some(Solver::Qp),
        _ => Some(Solver::Riccati),
    });
    let reproduce = checker.optional(section, "reproduce", &mut ok, |c, e| match c.name(e)? {
        "gmr" => Some(Reproduce::Gmr),
        "gmr_lqt" => Some(Reproduce::GmrLqt),
        _ => Some(Reproduce::Lqt),
    });
    let mut limits = Vec::new();
    let mut families: Vec<(String, Family, Span)> = Vec::new();
    for (key, target) in [
        ("limits", LimitTarget::Value),
        ("rate_limits", LimitTarget::Rate),
        ("control_limits", LimitTarget::Control),
    ] {
        let Some(mapping) = table.table(key) else {
            continue;
        };
        for limit_entry in &mapping.entries {
            match limit(checker, limit_entry, target, blocks, &mut families) {
                Some(Some(limit)) => limits.push(limit),
                // The layout is unknown: the limit cannot be checked further.
                Some(None) => {}
                None => ok = false,
            }
        }
    }
    // Durations need the time step; when it is wrong, that is already reported.
    dt?;
    ok.then_some(Controller {
        horizon,
        r,
        q_reg,
        solver,
        reproduce,
        limits,
    })
}

fn control_weight(
    checker: &mut Checker<'_>,
    entry: &Entry,
    blocks: Option<&[Block]>,
) -> Option<ControlWeight> {
    let Value::Table(per_block) = &entry.value.node else {
        return Some(ControlWeight::Uniform(checker.positive(entry, Dim::Plain)?));
    };
    let mut weights = Vec::with_capacity(per_block.entries.len());
    let mut ok = true;
    for block_entry in &per_block.entries {
        if let Some(blocks) = blocks
            && !blocks
                .iter()
                .any(|block| block.name == block_entry.key.node)
        {
            report_unknown_block(checker, blocks, block_entry);
            ok = false;
            continue;
        }
        match checker.positive(block_entry, Dim::Plain) {
            Some(weight) => weights.push((block_entry.key.node.clone(), weight)),
            None => ok = false,
        }
    }
    if let Some(blocks) = blocks
        && ok
    {
        for block in blocks {
            if !weights.iter().any(|(name, _)| *name == block.name) {
                checker.report(SemanticError::Missing {
                    span: entry.key.span,
                    what: format!("a weight for block `{}`", block.name),
                    within: "`r`".to_string(),
                    example: "r { position = 9, orientation = 9 }",
                });
                ok = false;
            }
        }
    }
    ok.then_some(ControlWeight::PerBlock(weights))
}

/// One block's limits. `Some(None)` when the layout is unknown and the limit was only
/// partly checked.
fn limit(
    checker: &mut Checker<'_>,
    entry: &Entry,
    target: LimitTarget,
    blocks: Option<&[Block]>,
    families: &mut Vec<(String, Family, Span)>,
) -> Option<Option<Limit>> {
    let Value::Table(bounds) = &entry.value.node else {
        return None;
    };
    let Some(blocks) = blocks else {
        return Some(None);
    };
    let Some(block) = blocks.iter().find(|block| block.name == entry.key.node) else {
        report_unknown_block(checker, blocks, entry);
        return None;
    };
    let dim = match (block.space, target) {
        // Quaternion coefficients and their rates carry no unit.
        (Space::Quaternion, _) => Dim::Plain,
        (_, LimitTarget::Value) => Dim::PlainOr(VALUE_KINDS),
        (_, LimitTarget::Rate) => Dim::PlainOr(RATE_KINDS),
        (_, LimitTarget::Control) => Dim::PlainOr(CONTROL_KINDS),
    };
    let n = block.space.dim();
    let mut read =
        |checker: &mut Checker<'_>, key: &str| -> Result<Option<(Vec<f64>, &Entry)>, ()> {
            let Some(bound) = bounds.get(key) else {
                return Ok(None);
            };
            let values = checker.values(bound, dim, Len::EachOrAll(n)).ok_or(())?;
            if let Some(family) = unit_family(checker, bound) {
                check_family(checker, &block.name, family, bound, families)?;
            }
            Ok(Some((values, bound)))
        };
    let min = read(checker, "min");
    let max = read(checker, "max");
    let abs = read(checker, "abs");
    let (Ok(min), Ok(max), Ok(abs)) = (min, max, abs) else {
        return None;
    };
    let (low, high) = match (min, max, abs) {
        (Some((_, first)), _, Some((_, second))) | (None, Some((_, first)), Some((_, second))) => {
            checker.report(SemanticError::Conflict {
                first: first.key.span,
                second: second.key.span,
                first_key: first.key.node.clone(),
                second_key: "abs".to_string(),
            });
            return None;
        }
        (None, None, Some((abs, bound))) => {
            if let Some(bad) = abs.iter().find(|value| **value <= 0.0) {
                checker.require(false, bound, *bad, "above 0", None);
                return None;
            }
            (abs.iter().map(|value| -value).collect(), abs)
        }
        (min, max, None) => {
            let low = min
                .as_ref()
                .map_or(vec![f64::NEG_INFINITY; n], |(values, _)| values.clone());
            let high = max
                .as_ref()
                .map_or(vec![f64::INFINITY; n], |(values, _)| values.clone());
            if let (Some((_, min_entry)), Some((_, max_entry))) = (&min, &max) {
                for (coordinate, (lo, hi)) in low.iter().zip(&high).enumerate() {
                    if lo >= hi {
                        checker.report(SemanticError::EmptyRange {
                            min: min_entry.value.span,
                            max: max_entry.value.span,
                            key: entry.key.node.clone(),
                            coordinate: (n > 1).then_some(coordinate),
                            low: taskc_lang::format::float_text(*lo),
                            high: taskc_lang::format::float_text(*hi),
                        });
                        return None;
                    }
                }
            }
            (low, high)
        }
    };
    Some(Some(Limit {
        block: block.name.clone(),
        target,
        min: low,
        max: high,
        span: entry.key.span,
    }))
}

/// Whether a bound's unit says linear or angular.
fn unit_family(checker: &mut Checker<'_>, bound: &Entry) -> Option<Family> {
    let quantity = checker.resolve(&bound.value)?;
    kind(quantity.unit?).family()
}

fn check_family(
    checker: &mut Checker<'_>,
    block: &str,
    family: Family,
    bound: &Entry,
    families: &mut Vec<(String, Family, Span)>,
) -> Result<(), ()> {
    match families.iter().find(|(name, _, _)| name == block) {
        Some((_, first, first_span)) if *first != family => {
            checker.report(SemanticError::MixedFamilies {
                first: *first_span,
                second: bound.value.span,
                block: block.to_string(),
                first_family: first.describe(),
                second_family: family.describe(),
            });
            Err(())
        }
        Some(_) => Ok(()),
        None => {
            families.push((block.to_string(), family, bound.value.span));
            Ok(())
        }
    }
}
