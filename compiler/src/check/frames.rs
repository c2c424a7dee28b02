//! Task frames and where their poses come from.

use taskc_lang::{Entry, Table, Value};
use taskc_runtime::frames::Pose;
use taskc_runtime::{caps, quat};

use crate::check::Place;
use crate::check::values::{Checker, Dim};
use crate::errors::SemanticError;
use crate::task::{Block, Frame, FrameSource};
use crate::units::Kind;

const POSE_KEYS: &[&str] = &["position", "quat", "rpy"];
const COLUMN_KEYS: &[&str] = &["prefix", "varying"];

pub(crate) fn check(
    checker: &mut Checker<'_>,
    ast: &Table,
    root: Place<'_>,
    blocks: Option<&[Block]>,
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
        match source(checker, frame) {
            Some(source) => frames.push(Frame {
                name: frame.key.node.clone(),
                span: frame.key.span,
                source,
            }),
            None => ok = false,
        }
    }
    ok.then_some(frames)
}

fn source(checker: &mut Checker<'_>, frame: &Entry) -> Option<FrameSource> {
    let Value::Table(table) = &frame.value.node else {
        return None;
    };
    let from = match table.get("from") {
        Some(entry) => checker.name(entry)?,
        None => "columns",
    };
    let (allowed, because): (&[&str], &str) = match from {
        "columns" => (COLUMN_KEYS, "the pose is read from columns"),
        "pose" => (POSE_KEYS, "the pose is written in the task file"),
        _ => (&[], "the frame is the identity"),
    };
    let mut ok = true;
    for entry in &table.entries {
        let key = entry.key.node.as_str();
        if key != "from" && !allowed.contains(&key) {
            let help = if POSE_KEYS.contains(&key) {
                "add `from = pose` to give the pose here".to_string()
            } else {
                "remove it, or change `from`".to_string()
            };
            checker.report(SemanticError::DoesNotApply {
                span: entry.key.span,
                key: key.to_string(),
                because: format!("{because} (`from = {from}`)"),
                help,
            });
            ok = false;
        }
    }
    if !ok {
        return None;
    }
    match from {
        "columns" => columns(checker, frame, table),
        "pose" => pose(checker, frame, table),
        _ => Some(FrameSource::Identity),
    }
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
