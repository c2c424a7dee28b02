//! Task frames and where their poses come from.

use taskc_lang::{Entry, Table, Value};
use taskc_runtime::frames::{FrameKind, Pose};
use taskc_runtime::layout::Space;
use taskc_runtime::{caps, quat};

use crate::check::Place;
use crate::check::values::{Checker, Dim, Len};
use crate::errors::SemanticError;
use crate::task::{Block, Frame, FrameSource};
use crate::units::Kind;

const POSE_KEYS: &[&str] = &["position", "quat", "rpy"];
const POSE2_KEYS: &[&str] = &["position", "theta"];
const AFFINE_KEYS: &[&str] = &["A", "b"];
const COLUMN_KEYS: &[&str] = &["prefix", "varying"];

pub(crate) fn check(
    checker: &mut Checker<'_>,
    ast: &Table,
    root: Place<'_>,
    blocks: Option<&[Block]>,
    inputs: &[String],
) -> Option<Vec<Frame>> {
    let entry = checker.required(ast, "frame", root, "frame world { from = identity }")?;
    let Value::Table(table) = &entry.value.node else {
        return None;
    };
    if table.entries.is_empty() {
        if table.recovered {
            return None;
        }
        checker.report(SemanticError::Missing {
            span: entry.key.span,
            what: "at least one frame".to_string(),
            within: "the task file".to_string(),
            example: "frame world { from = identity }",
        });
        return None;
    }
    if let Some(extra) = table.entries.get(caps::MAX_FRAMES) {
        checker.report(SemanticError::OverLimit {
            span: extra.key.span,
            what: format!(
                "the task has {} frames, and taskc takes at most {}",
                table.entries.len(),
                caps::MAX_FRAMES
            ),
            help: "a task is seen from a few frames (objects, goals): keep the ones the motion depends on".to_string(),
        });
        return None;
    }
    let mut frames = Vec::with_capacity(table.entries.len());
    let mut ok = true;
    for frame in &table.entries {
        if let Some(block) =
            blocks.and_then(|blocks| blocks.iter().find(|block| block.name == frame.key.node))
        {
            checker.report(SemanticError::Clash {
                first: block.span,
                second: frame.key.span,
                name: frame.key.node.clone(),
                first_what: "state block",
                second_what: "frame",
            });
            ok = false;
        }
        match self::frame(checker, frame, blocks, inputs) {
            Some(checked) => frames.push(checked),
            None => ok = false,
        }
    }
    ok.then_some(frames)
}

/// A frame's kind, the blocks it acts on and where its value comes from.
fn frame(
    checker: &mut Checker<'_>,
    entry: &Entry,
    blocks: Option<&[Block]>,
    inputs: &[String],
) -> Option<Frame> {
    let Value::Table(table) = &entry.value.node else {
        return None;
    };
    let kind = match table.get("kind") {
        Some(kind) => match checker.name(kind)? {
            "pose2" => FrameKind::Pose2,
            "affine" => FrameKind::Affine,
            _ => FrameKind::Pose,
        },
        None => FrameKind::Pose,
    };
    let from = match table.get("from") {
        Some(entry) => checker.name(entry)?,
        None => "columns",
    };
    if !applicable_keys(checker, table, kind, from) {
        return None;
    }
    let acts_on = match blocks {
        Some(blocks) if from != "identity" => {
            Some(acts_on(checker, entry, table, kind, blocks, inputs)?)
        }
        _ => None,
    };
    let dim = acts_on.as_ref().map_or(0, |acted: &Vec<(String, Space)>| {
        acted.iter().map(|(_, space)| space.dim()).sum()
    });
    let source = match from {
        "columns" => columns(checker, entry, table)?,
        "identity" => FrameSource::Identity,
        _ => match kind {
            FrameKind::Pose => pose(checker, entry, table)?,
            FrameKind::Pose2 => pose2(checker, entry, table)?,
            FrameKind::Affine => affine(checker, entry, table, dim, acts_on.is_some())?,
        },
    };
    Some(Frame {
        name: entry.key.node.clone(),
        span: entry.key.span,
        kind,
        acts_on: acts_on
            .unwrap_or_default()
            .into_iter()
            .map(|(name, _)| name)
            .collect(),
        source,
    })
}

/// The keys that apply to a frame of `kind` whose value comes `from`; the others are
/// reported.
fn applicable_keys(checker: &mut Checker<'_>, table: &Table, kind: FrameKind, from: &str) -> bool {
    let constant_keys = match kind {
        FrameKind::Pose => POSE_KEYS,
        FrameKind::Pose2 => POSE2_KEYS,
        FrameKind::Affine => AFFINE_KEYS,
    };
    let (allowed, because): (&[&str], String) = match from {
        "columns" => (
            COLUMN_KEYS,
            "the value is read from columns (`from = columns`)".to_string(),
        ),
        "identity" => (
            &[],
            "the frame is the identity (`from = identity`)".to_string(),
        ),
        _ => (
            constant_keys,
            format!(
                "the value of this {} frame is written here (`from = {from}`)",
                kind.name()
            ),
        ),
    };
    let mut ok = true;
    for entry in &table.entries {
        let key = entry.key.node.as_str();
        let always = key == "from" || key == "kind" || (key == "acts_on" && from != "identity");
        if always || allowed.contains(&key) {
            continue;
        }
        let help = if constant_keys.contains(&key) {
            "add `from = constant` to give the value here".to_string()
        } else if let Some(owner) = FrameKind::ALL
            .into_iter()
            .find(|k| keys_of(*k).contains(&key))
        {
            format!(
                "`{key}` gives a {} frame: set `kind = {}`, or remove it",
                owner.name(),
                owner.name()
            )
        } else {
            "remove it, or change `from`".to_string()
        };
        checker.report(SemanticError::DoesNotApply {
            span: entry.key.span,
            key: key.to_string(),
            because: because.clone(),
            help,
        });
        ok = false;
    }
    ok
}

fn keys_of(kind: FrameKind) -> &'static [&'static str] {
    match kind {
        FrameKind::Pose => POSE_KEYS,
        FrameKind::Pose2 => POSE2_KEYS,
        FrameKind::Affine => AFFINE_KEYS,
    }
}

/// The blocks a frame acts on, in layout order: those `acts_on` names, or every block its
/// kind can act on. A block it cannot act on, and acting on nothing, are errors.
fn acts_on(
    checker: &mut Checker<'_>,
    frame: &Entry,
    table: &Table,
    kind: FrameKind,
    blocks: &[Block],
    inputs: &[String],
) -> Option<Vec<(String, Space)>> {
    let Some(entry) = table.get("acts_on") else {
        // Inputs pass through every frame: they are what the motion depends on.
        let acted: Vec<(String, Space)> = blocks
            .iter()
            .filter(|block| kind.can_act_on(block.space) && !inputs.contains(&block.name))
            .map(|block| (block.name.clone(), block.space))
            .collect();
        if acted.is_empty() {
            let help = match blocks.first() {
                Some(block) if kind != FrameKind::for_space(block.space) => format!(
                    "set `kind = {}` for a frame that acts on `{}` ({})",
                    FrameKind::for_space(block.space).name(),
                    block.name,
                    String::from(block.space)
                ),
                _ => "remove the frame, or give the state a block it can act on".to_string(),
            };
            checker.report(SemanticError::ActsOnNothing {
                span: frame.key.span,
                frame: frame.key.node.clone(),
                kind: kind.name(),
                what: kind.acts_on_what(),
                help,
            });
            return None;
        }
        return Some(acted);
    };
    let Value::List(list) = &entry.value.node else {
        return None;
    };
    let mut ok = true;
    let mut named = Vec::new();
    for item in &list.items {
        let (Value::Name(name) | Value::Str(name)) = &item.node else {
            ok = false;
            continue;
        };
        let Some(block) = blocks.iter().find(|block| &block.name == name) else {
            let known: Vec<String> = blocks.iter().map(|block| block.name.clone()).collect();
            checker.report(SemanticError::UnknownName {
                span: item.span,
                what: "state block",
                name: name.clone(),
                suggestion: taskc_lang::errors::suggest(name, known.iter().map(String::as_str)),
                known,
            });
            ok = false;
            continue;
        };
        if inputs.contains(name) {
            checker.report(SemanticError::InputActedOn {
                span: item.span,
                frame: frame.key.node.clone(),
                block: name.clone(),
            });
            ok = false;
            continue;
        }
        if !kind.can_act_on(block.space) {
            checker.report(SemanticError::CannotActOn {
                span: item.span,
                frame: frame.key.node.clone(),
                kind: kind.name(),
                what: kind.acts_on_what(),
                block: block.name.clone(),
                space: String::from(block.space),
                help: format!(
                    "a frame that acts on `{}` is `kind = {}`; or leave `{}` out of `acts_on`, and it passes through the frame unchanged",
                    block.name,
                    FrameKind::for_space(block.space).name(),
                    block.name
                ),
            });
            ok = false;
            continue;
        }
        named.push(name.clone());
    }
    if named.is_empty() && ok {
        checker.report(SemanticError::ActsOnNothing {
            span: entry.value.span,
            frame: frame.key.node.clone(),
            kind: kind.name(),
            what: kind.acts_on_what(),
            help:
                "name at least one block, or leave `acts_on` out for every block the kind acts on"
                    .to_string(),
        });
        return None;
    }
    ok.then(|| {
        blocks
            .iter()
            .filter(|block| named.contains(&block.name))
            .map(|block| (block.name.clone(), block.space))
            .collect()
    })
}

fn columns(checker: &mut Checker<'_>, frame: &Entry, table: &Table) -> Option<FrameSource> {
    let prefix = match table.get("prefix") {
        Some(entry) => {
            let prefix = checker.string(entry)?;
            if prefix.trim().is_empty() {
                checker.report(SemanticError::OutOfRange {
                    span: entry.value.span,
                    key: "prefix".to_string(),
                    value: "empty".to_string(),
                    range: "a non-empty column prefix".to_string(),
                    help: Some(format!(
                        "leave it out to use the frame's name, `{}`",
                        frame.key.node
                    )),
                });
                return None;
            }
            prefix.to_string()
        }
        None => frame.key.node.clone(),
    };
    let varying = match table.get("varying") {
        Some(entry) => checker.boolean(entry)?,
        None => false,
    };
    Some(FrameSource::Columns { prefix, varying })
}

fn pose(checker: &mut Checker<'_>, frame: &Entry, table: &Table) -> Option<FrameSource> {
    let place = crate::check::Place {
        span: frame.key.span,
        within: &format!("frame `{}`", frame.key.node),
        recovered: table.recovered,
    };
    let position = checker
        .required(table, "position", place, "position = [0.5, 0, 0.2] m")
        .and_then(|entry| checker.vector::<3>(entry, Dim::Of(Kind::Length)));
    let quat = match (table.get("quat"), table.get("rpy")) {
        (Some(quat), Some(rpy)) => {
            checker.report(SemanticError::Conflict {
                first: quat.key.span,
                second: rpy.key.span,
                first_key: "quat".to_string(),
                second_key: "rpy".to_string(),
            });
            None
        }
        (Some(entry), None) => unit_quaternion(checker, entry),
        (None, Some(entry)) => checker
            .vector::<3>(entry, Dim::Of(Kind::Angle))
            .map(|[roll, pitch, yaw]| quat::from_rpy(roll, pitch, yaw)),
        (None, None) => Some([1.0, 0.0, 0.0, 0.0]),
    };
    // Both parts are checked above (finite values, a unit quaternion within the one
    // tolerance Pose::new applies), so the pose exists; `ok()` only avoids a panic path.
    let pose = Pose::new(position?, quat?).ok()?;
    Some(FrameSource::Pose { pose })
}

fn unit_quaternion(checker: &mut Checker<'_>, entry: &Entry) -> Option<[f64; 4]> {
    let quat = checker.vector::<4>(entry, Dim::Plain)?;
    let norm = quat::norm(quat);
    if (norm - 1.0).abs() > quat::UNIT_TOLERANCE {
        let normalised = if norm > 0.0 {
            let parts: Vec<String> = quat.iter().map(|c| format!("{:.6}", c / norm)).collect();
            format!("quat = [{}]", parts.join(", "))
        } else {
            "quat = [1, 0, 0, 0]".to_string()
        };
        checker.report(SemanticError::NotUnit {
            span: entry.value.span,
            norm,
            normalised,
        });
        return None;
    }
    Some(quat)
}

fn pose2(checker: &mut Checker<'_>, frame: &Entry, table: &Table) -> Option<FrameSource> {
    let place = crate::check::Place {
        span: frame.key.span,
        within: &format!("frame `{}`", frame.key.node),
        recovered: table.recovered,
    };
    let position = checker
        .required(table, "position", place, "position = [0.5, 0] m")
        .and_then(|entry| checker.vector::<2>(entry, Dim::Of(Kind::Length)));
    let theta = match table.get("theta") {
        Some(entry) => checker.scalar(entry, Dim::Of(Kind::Angle)),
        None => Some(0.0),
    };
    Some(FrameSource::Pose2 {
        position: position?,
        theta: theta?,
    })
}

/// A constant affine frame: `b` of `dim` values and `A` of `dim^2`, row by row, plain
/// numbers in the blocks' SI units. `A` must be invertible.
fn affine(
    checker: &mut Checker<'_>,
    frame: &Entry,
    table: &Table,
    dim: usize,
    known: bool,
) -> Option<FrameSource> {
    let place = crate::check::Place {
        span: frame.key.span,
        within: &format!("frame `{}`", frame.key.node),
        recovered: table.recovered,
    };
    let b_entry = checker.required(table, "b", place, "b = [0, 0]");
    let place = crate::check::Place {
        span: frame.key.span,
        within: &format!("frame `{}`", frame.key.node),
        recovered: table.recovered,
    };
    let a_entry = checker.required(table, "A", place, "A = [1, 0, 0, 1]");
    let (b_entry, a_entry) = (b_entry?, a_entry?);
    if !known {
        return None;
    }
    let b = checker.values(b_entry, Dim::Plain, Len::Exactly(dim));
    let a = checker.values(a_entry, Dim::Plain, Len::Exactly(dim * dim));
    let (b, a) = (b?, a?);
    let rows: Vec<Vec<f64>> = a.chunks(dim).map(<[f64]>::to_vec).collect();
    if let Err(error) = taskc_runtime::plan::affine_of(&rows, &b) {
        let condition = match error {
            taskc_runtime::error::FrameError::Singular { condition } => condition,
            _ => f64::INFINITY,
        };
        checker.report(SemanticError::Singular {
            span: a_entry.value.span,
            frame: frame.key.node.clone(),
            condition,
        });
        return None;
    }
    Some(FrameSource::Affine { a: rows, b })
}
