//! Output files of a reproduction: the trajectory as CSV with the demonstrations' column
//! names, and the controller's time-varying gains as JSON for a robot's own control loop.

use serde::Serialize;

use crate::plan::Program;
use crate::skill::Reproduction;

/// The prefix that moves one of the writer's own columns out of the way of a task column.
pub const OWN_PREFIX: &str = "taskc.";

/// The column names of a trajectory file: `t`, the values' columns, the rates' columns
/// (`NAME.rate` where the demonstrations had none), then `state`.
///
/// No name appears twice, so that the file can be read back (as a `--takeover`, say): the
/// task's own columns keep their names, and a column the writer adds (`t`, `state`, or a
/// generated `NAME.rate`) whose name is already taken gets the prefix `taskc.`, as many
/// times as it takes to be free (`t` becomes `taskc.t`, then `taskc.taskc.t`). The
/// generated rates are named first, then `t`, then `state`. The header is then unique
/// unless the task itself names one column twice, which [`first_repeat`] tells.
pub fn header(program: &Program) -> Vec<String> {
    let columns = &program.spec.columns;
    let values = columns.value_names(&program.spec.layout);
    let own: Vec<&String> = values
        .iter()
        .flatten()
        .chain(columns.rates.iter().flatten().flatten())
        .collect();
    let mut taken: std::collections::HashSet<String> = own.iter().map(|s| s.to_string()).collect();
    let mut rates = Vec::new();
    for (values, explicit) in values.iter().zip(&columns.rates) {
        match explicit {
            Some(explicit) => rates.extend(explicit.iter().cloned()),
            None => rates.extend(
                values
                    .iter()
                    .map(|name| free_name(format!("{name}.rate"), &mut taken)),
            ),
        }
    }
    let time = free_name("t".to_string(), &mut taken);
    let state = free_name("state".to_string(), &mut taken);
    let mut names = vec![time];
    names.extend(values.iter().flatten().cloned());
    names.extend(rates);
    names.push(state);
    names
}

/// `name`, or `name` behind as many [`OWN_PREFIX`]es as it takes to be free; then taken.
fn free_name(mut name: String, taken: &mut std::collections::HashSet<String>) -> String {
    while taken.contains(&name) {
        name = format!("{OWN_PREFIX}{name}");
    }
    taken.insert(name.clone());
    name
}

/// The first name that appears a second time in `names`, if any.
pub fn first_repeat(names: &[String]) -> Option<&str> {
    let mut seen = std::collections::HashSet::new();
    names
        .iter()
        .find(|name| !seen.insert(name.as_str()))
        .map(String::as_str)
}

/// The trajectory as CSV: one row per step, time in seconds from 0, positions and
/// quaternions then their rates, and the HSMM state planned at that step (1-based).
pub fn to_csv(program: &Program, reproduction: &Reproduction) -> String {
    let mut writer = csv::Writer::from_writer(Vec::new());
    let failed = "writing CSV to memory cannot fail";
    writer.write_record(header(program)).expect(failed);
    for t in 0..reproduction.states.ncols() {
        let mut record = vec![format_number(t as f64 * program.spec.dt)];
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

/// The plan of a reproduction as CSV (`taskc run --states`): one row per step, time in
/// seconds from 0, the planned state (1-based, as the trajectory's `state` column), and the
/// rescaled forward variable `h_t,i` of every state (`h.1` ... `h.K`), which sums to one.
pub fn states_csv(program: &Program, reproduction: &Reproduction) -> String {
    let shares = reproduction.plan.shares();
    let mut writer = csv::Writer::from_writer(Vec::new());
    let failed = "writing CSV to memory cannot fail";
    let mut header = vec!["t".to_string(), "state".to_string()];
    header.extend((1..=shares.nrows()).map(|i| format!("h.{i}")));
    writer.write_record(header).expect(failed);
    for (t, column) in shares.column_iter().enumerate() {
        let mut record = vec![
            format_number(t as f64 * program.spec.dt),
            (reproduction.plan.states[t] + 1).to_string(),
        ];
        record.extend(column.iter().map(|&h| format_number(h)));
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
            t: (start + i) as f64 * program.spec.dt,
            target: target.iter().copied().collect(),
            stiffness: rows(&gains.stiffness),
            damping: rows(&gains.damping),
            feedforward: gains.feedforward.iter().copied().collect(),
        })
        .collect();
    let file = GainsFile {
        format: "taskc-gains",
        version: 1,
        task: &program.spec.task,
        dt: program.spec.dt,
        columns: program
            .spec
            .columns
            .values
            .iter()
            .flatten()
            .cloned()
            .collect(),
        steps,
    };
    serde_json::to_string_pretty(&file).expect("gains are plain data") + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hsmm::StatePlan;
    use crate::layout::{Block, Layout, Space};
    use crate::plan::{Columns, ControllerPlan, FORMAT_VERSION, TaskSpec};
    use nalgebra::DMatrix;

    fn names(list: &[&str]) -> Vec<String> {
        list.iter().map(|name| name.to_string()).collect()
    }

    /// A program with two R2 blocks named `a` and `b`, with these value columns and,
    /// optionally, rate columns.
    fn program(values: [&[&str]; 2], rates: [Option<&[&str]>; 2]) -> Program {
        let blocks = ["a", "b"]
            .iter()
            .map(|name| Block {
                name: name.to_string(),
                space: Space::Euclidean(2),
            })
            .collect();
        let layout = Layout::new(blocks, 1).unwrap();
        Program {
            controller: ControllerPlan::new(layout.value_dim(), 3),
            spec: TaskSpec {
                version: FORMAT_VERSION,
                task: "header".to_string(),
                dt: 0.5,
                columns: Columns {
                    values: values.iter().map(|list| names(list)).collect(),
                    rates: rates.iter().map(|list| list.map(names)).collect(),
                    clocks: vec![],
                },
                inputs: vec![],
                temporal: crate::plan::Temporal::Hsmm,
                layout,
                frames: vec![],
            },
            scene: None,
        }
    }

    /// Unique both by [`first_repeat`] and by sorting and removing repeats.
    fn assert_unique(header: &[String]) {
        assert_eq!(first_repeat(header), None, "{header:?}");
        let mut sorted = header.to_vec();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), header.len(), "{header:?}");
    }

    #[test]
    fn a_header_without_clashes_is_as_before() {
        let header = header(&program(
            [&["x", "y"], &["u", "v"]],
            [None, Some(&["du", "dv"])],
        ));
        assert_eq!(
            header,
            names(&[
                "t", "x", "y", "u", "v", "x.rate", "y.rate", "du", "dv", "state"
            ])
        );
    }

    #[test]
    fn the_writers_columns_give_way_to_the_tasks() {
        let cases: [(Program, &[&str]); 4] = [
            (
                program([&["t", "y"], &["u", "v"]], [None, None]),
                &[
                    "taskc.t", "t", "y", "u", "v", "t.rate", "y.rate", "u.rate", "v.rate", "state",
                ],
            ),
            (
                program([&["state", "t"], &["u", "v"]], [None, Some(&["du", "dv"])]),
                &[
                    "taskc.t",
                    "state",
                    "t",
                    "u",
                    "v",
                    "state.rate",
                    "t.rate",
                    "du",
                    "dv",
                    "taskc.state",
                ],
            ),
            // A generated rate named like a real column, and a prefixed name that is taken.
            (
                program(
                    [&["x", "y"], &["x.rate", "taskc.t"]],
                    [None, Some(&["t", "dv"])],
                ),
                &[
                    "taskc.taskc.t",
                    "x",
                    "y",
                    "x.rate",
                    "taskc.t",
                    "taskc.x.rate",
                    "y.rate",
                    "t",
                    "dv",
                    "state",
                ],
            ),
            (
                program(
                    [&["x", "y"], &["u", "v"]],
                    [None, Some(&["x.rate", "state"])],
                ),
                &[
                    "t",
                    "x",
                    "y",
                    "u",
                    "v",
                    "taskc.x.rate",
                    "y.rate",
                    "x.rate",
                    "state",
                    "taskc.state",
                ],
            ),
        ];
        for (program, expected) in cases {
            let header = header(&program);
            assert_eq!(header, names(expected));
            assert_unique(&header);
        }
        assert_eq!(first_repeat(&names(&["t", "x", "t"])), Some("t"));
    }

    #[test]
    fn the_written_file_reads_back_with_a_unique_header() {
        let program = program([&["t", "y"], &["state", "v"]], [None, None]);
        let steps = 3;
        let reproduction = Reproduction {
            states: DMatrix::from_fn(8, steps, |r, c| (r * 10 + c) as f64),
            plan: StatePlan {
                states: vec![0, 0, 1],
                occupancy: DMatrix::zeros(2, steps),
            },
            gains: vec![],
            targets: vec![],
            observed: 1,
        };
        let text = to_csv(&program, &reproduction);
        let mut reader = csv::Reader::from_reader(text.as_bytes());
        let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
        assert_unique(&header);
        assert_eq!(header[0], "taskc.t");
        assert_eq!(header[9], "taskc.state");
        let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
        // The task's `t` column holds the state's first value, the writer's the time.
        assert_eq!(&rows[2][0], "1");
        assert_eq!(&rows[2][1], "2");
        assert_eq!(&rows[2][9], "2");
    }
}
