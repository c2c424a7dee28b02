//! `taskc compile TASK [--format text|json] [-o PLAN]`

use std::path::Path;

use serde_json::json;

use crate::output::{Format, emit};
use crate::pipeline::{Failure, check_outputs, lower};

pub fn run(task: &Path, format: Format, output: Option<&Path>) -> Result<(), Failure> {
    let compiled = lower(task, format)?;
    if let Some(output) = output {
        check_outputs(&compiled.inputs, &[("-o", output)])?;
    }
    let lowered = &compiled.lowered;
    let text = match format {
        Format::Text => format!("{}\n\n{}\n", lowered.plan, lowered.program),
        Format::Json => {
            let value = json!({ "plan": lowered.plan, "program": lowered.program });
            serde_json::to_string_pretty(&value).expect("plans are plain data") + "\n"
        }
    };
    emit(output, &text)?;
    Ok(())
}
