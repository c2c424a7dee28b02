//! `taskc compile TASK [--format text|json] [-o PLAN]`

use std::path::Path;

use serde_json::json;

use crate::output::emit;
use crate::pipeline::{Failure, lower};

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlanFormat {
    Text,
    Json,
}

pub fn run(task: &Path, format: PlanFormat, output: Option<&Path>) -> Result<(), Failure> {
    let lowered = lower(task)?;
    let text = match format {
        PlanFormat::Text => format!("{}\n\n{}\n", lowered.plan, lowered.program),
        PlanFormat::Json => {
            let value = json!({ "plan": lowered.plan, "program": lowered.program });
            serde_json::to_string_pretty(&value).expect("plans are plain data") + "\n"
        }
    };
    emit(output, &text)?;
    Ok(())
}
