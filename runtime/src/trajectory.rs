//! Output files of a reproduction: the trajectory as CSV with the demonstrations' column
//! names, and the controller's time-varying gains as JSON for a robot's own control loop.

use serde::Serialize;

use crate::plan::Program;
use crate::skill::Reproduction;

/// The column names of a trajectory file: `t`, the values' columns, the rates' columns
/// (`NAME.rate` where the demonstrations had none), then `state`.
pub fn header(program: &Program) -> Vec<String> {
    let mut names = vec!["t".to_string()];
    names.extend(program.columns.values.iter().flatten().cloned());
    for (values, rates) in program.columns.values.iter().zip(&program.columns.rates) {
        match rates {
            Some(rates) => names.extend(rates.iter().cloned()),
            None => names.extend(values.iter().map(|name| format!("{name}.rate"))),
        }
    }
    names.push("state".to_string());
    names
}

/// The trajectory as CSV: one row per step, time in seconds from 0, positions and
/// quaternions then their rates, and the HSMM state planned at that step (1-based).
pub fn to_csv(program: &Program, reproduction: &Reproduction) -> String {
    let mut writer = csv::Writer::from_writer(Vec::new());
    let failed = "writing CSV to memory cannot fail";
    writer.write_record(header(program)).expect(failed);
    for t in 0..reproduction.states.ncols() {
        let mut record = vec![format_number(t as f64 * program.dt)];
        record.extend(
            reproduction
                .states
                .column(t)
                .iter()
                .map(|&value| format_number(value)),
        );
        record.push((reproduction.plan.states[t] + 1).to_string());
        writer.write_record(record).expect(failed);
    }
    String::from_utf8(writer.into_inner().expect(failed)).expect("CSV of numbers is UTF-8")
}

/// The shortest text that reads back to the same number.
fn format_number(value: f64) -> String {
    let text = format!("{value}");
    if text == "-0" { "0".to_string() } else { text }
}

#[derive(Serialize)]
struct GainsFile<'a> {
    format: &'static str,
    version: u32,
    task: &'a str,
    dt: f64,
    /// The coordinates the gains act on, in order.
    columns: Vec<String>,
    /// The control is `stiffness (target_x - x) + damping (target_v - dx) + feedforward`.
    steps: Vec<GainStep>,
}

#[derive(Serialize)]
struct GainStep {
    t: f64,
    target: Vec<f64>,
    stiffness: Vec<Vec<f64>>,
    damping: Vec<Vec<f64>>,
    feedforward: Vec<f64>,
}

/// The gains of a Riccati reproduction (Eq. 18) as JSON, one entry per controlled step.
pub fn gains_json(program: &Program, reproduction: &Reproduction) -> String {
    let rows = |m: &nalgebra::DMatrix<f64>| {
        m.row_iter()
            .map(|row| row.iter().copied().collect())
            .collect()
    };
    let start = reproduction.observed - 1;
    let steps = reproduction
        .gains
        .iter()
        .zip(&reproduction.targets)
        .enumerate()
        .map(|(i, (gains, target))| GainStep {
            t: (start + i) as f64 * program.dt,
            target: target.iter().copied().collect(),
            stiffness: rows(&gains.stiffness),
            damping: rows(&gains.damping),
            feedforward: gains.feedforward.iter().copied().collect(),
        })
        .collect();
    let file = GainsFile {
        format: "taskc-gains",
        version: 1,
        task: &program.task,
        dt: program.dt,
        columns: program.columns.values.iter().flatten().cloned().collect(),
        steps,
    };
    serde_json::to_string_pretty(&file).expect("gains are plain data") + "\n"
}
