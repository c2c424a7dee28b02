//! `cargo run --release -p taskc-sim --example calibrate [N]`: the label-free statistics of
//! the paper's valve recordings (`data/baxter_valve`) beside those of N demonstrations (50 by
//! default) of each teacher, in the paper's situations repeated: the table of EXPERIMENTS.md,
//! "The recordings against the teacher".

use std::path::Path;

use taskc_runtime::data::CsvTable;
use taskc_runtime::quat;
use taskc_sim::arm::Arm;
use taskc_sim::calibration::{self, PHASES, Recording, Summary};
use taskc_sim::style::Teacher;
use taskc_sim::teacher::{demonstrate_valve, valve_angles, valve_variation};
use taskc_sim::valve::ValveScene;

fn main() {
    let count: usize = std::env::args()
        .nth(1)
        .and_then(|n| n.parse().ok())
        .unwrap_or(50);
    let recorded = recordings();
    let mut columns = vec![("recordings (8)".to_string(), summarise(&recorded))];
    for (name, teacher) in [("human", Teacher::Human), ("scripted", Teacher::Scripted)] {
        let taught = taught(teacher, count);
        columns.push((format!("{name} ({count})"), summarise(&taught)));
    }
    print(&columns);
}

fn summarise(set: &[(Recording, f64)]) -> Summary {
    let measured: Vec<_> = set
        .iter()
        .map(|(recording, _)| calibration::measure(recording).expect("phases"))
        .collect();
    let turns: Vec<f64> = set.iter().map(|(_, turn)| *turn).collect();
    Summary::of(&measured, &turns)
}

fn taught(teacher: Teacher, count: usize) -> Vec<(Recording, f64)> {
    let arm = Arm::baxter_right();
    valve_angles(count, true, 0)
        .into_iter()
        .enumerate()
        .map(|(i, angle)| {
            let scene = ValveScene::new(angle);
            let shown = demonstrate_valve(&arm, &scene, &valve_variation(teacher, i as u64), 200)
                .expect("feasible");
            let recording = Recording {
                poses: shown.poses,
                start_handle: shown.frames[0].pose,
                goal_handle: shown.frames[1].pose,
                dt: 0.1,
            };
            (recording, angle.abs())
        })
        .collect()
}

fn recordings() -> Vec<(Recording, f64)> {
    (1..=8)
        .map(|number| {
            let path = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../data/baxter_valve")
                .join(format!("demo_{number}.csv"));
            let table = CsvTable::read(&path).expect("bundled recording");
            let recording = Recording::from_table(&table, 0.1).expect("the valve's columns");
            let turn = quat::angle_between(
                recording.start_handle.orientation,
                recording.goal_handle.orientation,
            );
            (recording, turn)
        })
        .collect()
}

fn print(columns: &[(String, Summary)]) {
    let header: Vec<&str> = columns.iter().map(|(name, _)| name.as_str()).collect();
    println!("| what | {} |", header.join(" | "));
    println!("|---|{}", "---|".repeat(columns.len()));
    let row = |what: &str, cell: &dyn Fn(&Summary) -> String| {
        let cells: Vec<String> = columns.iter().map(|(_, s)| cell(s)).collect();
        println!("| {what} | {} |", cells.join(" | "));
    };
    for (p, phase) in PHASES.iter().enumerate() {
        row(&format!("{phase} s: mean / std / CV"), &|s| {
            let (mean, std) = s.durations[p];
            format!("{mean:.2} / {std:.2} / {:.2}", std / mean.max(1e-12))
        });
    }
    row("TURN s = a + b per 180 deg, residual CV", &|s| {
        let (a, b, r) = s.turn_fit;
        format!(
            "{a:.2} + {:.2}, {:.2}",
            b * std::f64::consts::PI,
            r / s.durations[3].0
        )
    });
    row(
        "grasp from the start handle: spread mm / bias mm / orientation deg",
        &|s| {
            format!(
                "{:.1} / {:.1} / {:.1}",
                s.grasp_spread * 1e3,
                s.grasp_bias.norm() * 1e3,
                s.grasp_turn.to_degrees()
            )
        },
    );
    row("hold from the goal handle: spread mm / bias mm", &|s| {
        format!(
            "{:.1} / {:.1}",
            s.hold_spread * 1e3,
            s.hold_bias.norm() * 1e3
        )
    });
    row("stopping inside GO / TURN / RETREAT", &|s| {
        let [go, turn, retreat] = s.stopping.map(|f| f * 100.0);
        format!("{go:.0} / {turn:.0} / {retreat:.0} %")
    });
    row("jitter in the holds: mm / deg", &|s| {
        format!("{:.2} / {:.3}", s.tremor * 1e3, s.tremor_angle.to_degrees())
    });
}
