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
        Format::Text => format!(
            "{}\n\n{}\n{}",
            lowered.plan,
            lowered.program,
            defaults_text(&lowered.defaults)
        ),
        Format::Json => {
            let value = json!({
                "plan": lowered.plan,
                "program": lowered.program,
                "defaults": lowered.defaults,
            });
            serde_json::to_string_pretty(&value).expect("plans are plain data") + "\n"
        }
    };
    emit(output, &text)?;
    Ok(())
}

/// The settings the file leaves out, as `compile` prints them after the plans.
fn defaults_text(defaults: &[String]) -> String {
    if defaults.is_empty() {
        return String::new();
    }
    let mut text = "\ndefaults taken for settings the file leaves out:\n".to_string();
    for line in defaults {
        text.push_str(&format!("  {line}\n"));
    }
    text
}
