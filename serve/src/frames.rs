//! The frames of a message: each frame the task reads from columns, given by name with its
//! values keyed like its CSV columns without the prefix. They are read as one row of a
//! frames file would be (`taskc run --frames`), so a message's frame is checked exactly as a
//! file's: a pose's quaternion must be unit, an affine frame's matrix invertible.

use std::path::PathBuf;

use taskc_runtime::data::{CsvTable, frames_of};
use taskc_runtime::frames::Frame;
use taskc_runtime::plan::{FrameSource, TaskSpec};

use crate::protocol::{ErrorReply, FramesMessage, clip};

/// The frames' poses from `message`, which gives every frame the task reads from columns.
pub fn frames_from(spec: &TaskSpec, message: &FramesMessage) -> Result<Vec<Frame>, ErrorReply> {
    let from_columns: Vec<&str> = spec
        .frames
        .iter()
        .filter(|frame| matches!(frame.source, FrameSource::Columns { .. }))
        .map(|frame| frame.name.as_str())
        .collect();
    if let Some(name) = message
        .keys()
        .find(|name| !from_columns.contains(&name.as_str()))
    {
        let fixed = spec.frames.iter().any(|frame| &frame.name == name);
        let why = if fixed {
            format!("frame `{name}` is fixed by the task, not read from columns")
        } else {
            format!("the task has no frame `{}`", clip(name))
        };
        return Err(frame_error(format!(
            "{why}; the frames to give are: {}",
            names(&from_columns)
        )));
    }
    let mut header = Vec::new();
    let mut row = Vec::new();
    for frame in &spec.frames {
        let (FrameSource::Columns { prefix, .. }, Some(columns)) =
            (&frame.source, frame.columns(&spec.layout))
        else {
            continue;
        };
        let keys: Vec<&str> = columns
            .iter()
            .map(|column| column.strip_prefix(prefix.as_str()).unwrap_or(column))
            .map(|key| key.strip_prefix('.').unwrap_or(key))
            .collect();
        let Some(values) = message.get(&frame.name) else {
            return Err(frame_error(format!(
                "frame `{}` is not given; give {{\"{}\": {{{}}}}}",
                frame.name,
                frame.name,
                keys.iter()
                    .map(|key| format!("\"{key}\": ..."))
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        };
        if let Some(key) = values.keys().find(|key| !keys.contains(&key.as_str())) {
            return Err(frame_error(format!(
                "frame `{}` has no value `{}`: its values are {}",
                frame.name,
                clip(key),
                names(&keys)
            )));
        }
        for (key, column) in keys.iter().zip(&columns) {
            let Some(value) = values.get(*key) else {
                return Err(frame_error(format!(
                    "frame `{}` lacks `{key}`: its values are {}",
                    frame.name,
                    names(&keys)
                )));
            };
            header.push(column.clone());
            row.push(*value);
        }
    }
    let table = CsvTable {
        path: PathBuf::from("the message's frames"),
        header,
        rows: vec![row],
    };
    let poses = frames_of(&table, spec).map_err(|error| frame_error(error.to_string()))?;
    Ok(poses.iter().map(|poses| poses.at(0).clone()).collect())
}

fn names(names: &[&str]) -> String {
    if names.is_empty() {
        return "none".to_string();
    }
    names.join(", ")
}

fn frame_error(message: String) -> ErrorReply {
    ErrorReply::new("E0706", message)
}
