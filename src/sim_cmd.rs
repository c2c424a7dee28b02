//! `taskc sim demos SCENE -n N -o DIR [--seed S] [--preset paper] [--teacher human|scripted]
//! [--steps ROWS] [--dt SECONDS]`
//! and `taskc sim dance -o DIR [--seed S] [--steps ROWS]`.

use std::path::PathBuf;

use clap::ValueEnum;
use taskc_sim::style::Teacher;
use taskc_sim::teacher::{DemoSet, WriteError, write_pick_place_demos, write_valve_demos};

use crate::output::{Format, stdout};
use crate::pipeline::{Failure, unlocated};

/// The bundled scenes the teacher can demonstrate.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SceneArg {
    /// The valve of Sec. IV-B, on Baxter's right arm.
    Valve,
    /// The pick-and-place over an obstacle of Sec. IV-C.
    #[value(name = "pick_place")]
    PickPlace,
}

/// The demonstration protocols.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PresetArg {
    /// The paper's: valve initial angles 180, 135, 90, 45, 157.5, 112.5, 67.5, 22.5 deg;
    /// the pick-and-place obstacle 6 to 20 cm high, raised in successive demonstrations.
    Paper,
}

/// The teachers.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TeacherArg {
    /// Timing, grasp, via points, stops and jitter as measured on `data/baxter_valve`.
    Human,
    /// Timing within ±15 %, the grasp within ±2 mm and ±2 deg, no jitter.
    Scripted,
}

impl From<TeacherArg> for Teacher {
    fn from(teacher: TeacherArg) -> Teacher {
        match teacher {
            TeacherArg::Human => Teacher::Human,
            TeacherArg::Scripted => Teacher::Scripted,
        }
    }
}

#[derive(clap::Args)]
pub struct DemosOptions {
    pub scene: SceneArg,
    /// How many demonstrations.
    #[arg(short = 'n', default_value_t = 8)]
    pub count: usize,
    /// The folder to write them into (created if missing).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Seed of the teacher's variability (and of the situations without --preset).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// A protocol of the paper's; without it the situations are drawn at random.
    #[arg(long, value_enum)]
    pub preset: Option<PresetArg>,
    /// Rows per demonstration.
    #[arg(long, default_value_t = 200)]
    pub steps: usize,
    /// Who demonstrates: `human` (the statistics of the paper's kinesthetic valve
    /// recordings) or `scripted` (the near noise-free teacher of the first experiments).
    #[arg(long, value_enum, default_value_t = TeacherArg::Human)]
    pub teacher: TeacherArg,
    /// Seconds between rows.
    #[arg(long, default_value_t = 0.1)]
    pub dt: f64,
    /// `text` (one path a line) or `json` (`{"files": [...]}`).
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

/// The most demonstrations one call writes, and rows per demonstration.
const MAX_DEMOS: usize = 10_000;
use taskc_runtime::caps::MAX_STEPS;

pub fn demos(options: &DemosOptions) -> Result<(), Failure> {
    if !(1..=MAX_DEMOS).contains(&options.count) {
        return Err(format!(
            "-n is {}, but must be between 1 and {MAX_DEMOS}",
            options.count
        )
        .into());
    }
    if !(2..=MAX_STEPS).contains(&options.steps) {
        return Err(format!(
            "--steps is {}, but a demonstration needs between 2 and {MAX_STEPS} rows",
            options.steps
        )
        .into());
    }
    if !(options.dt > 0.0 && options.dt.is_finite()) {
        return Err(format!(
            "--dt is {}, but must be a positive number of seconds",
            options.dt
        )
        .into());
    }
    let paper = options.preset == Some(PresetArg::Paper);
    let write = match options.scene {
        SceneArg::Valve => write_valve_demos,
        SceneArg::PickPlace => write_pick_place_demos,
    };
    let set = DemoSet {
        count: options.count,
        paper,
        seed: options.seed,
        steps: options.steps,
        dt: options.dt,
        teacher: options.teacher.into(),
    };
    let files = write(&options.output, &set).map_err(|error| match error {
        WriteError::Sim(error) => unlocated(&error, "", options.format),
        other => Failure::Message(other.to_string()),
    })?;
    print_files(&files, options.format);
    Ok(())
}

/// The files written: one path a line, or `{"files": [...]}`.
fn print_files(files: &[PathBuf], format: Format) {
    let paths: Vec<String> = files
        .iter()
        .map(|file| file.display().to_string())
        .collect();
    match format {
        Format::Text => stdout(
            &paths
                .iter()
                .map(|path| format!("{path}\n"))
                .collect::<String>(),
        ),
        Format::Json => stdout(&format!("{}\n", serde_json::json!({ "files": paths }))),
    }
}

#[derive(clap::Args)]
pub struct DanceOptions {
    /// The folder to write them into (created if missing).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Seed of the dance (its synergies) and of the noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Rows per subject.
    #[arg(long, default_value_t = 500)]
    pub steps: usize,
    /// Performances of the dance per subject (1 to 20), each with its own noise and timing:
    /// `subject_S_take_N.csv`. With 1, the files are `subject_S.csv`.
    #[arg(long, default_value_t = 1)]
    pub takes: usize,
    /// Only this subject (1 or 2); both by default.
    #[arg(long)]
    pub subject: Option<usize>,
    /// Round every value to this many decimals (1 to 17; 4 is a tenth of a millimetre)
    /// instead of writing the shortest form that reads back bit for bit.
    #[arg(long)]
    pub decimals: Option<usize>,
    /// `text` (one path a line) or `json` (`{"files": [...]}`).
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

/// `taskc sim dance -o DIR [--seed S] [--steps ROWS] [--takes N] [--subject S] [--decimals D]`:
/// whole-body recordings of each subject, `subject_1.csv` and `subject_2.csv`, or with
/// several takes `subject_1_take_1.csv`, ...
pub fn dance(options: &DanceOptions) -> Result<(), Failure> {
    use taskc_sim::dance;
    let message = |error: dance::DanceError| Failure::Message(error.to_string());
    let subjects = dance::subjects();
    let chosen: Vec<usize> = match options.subject {
        None => (1..=subjects.len()).collect(),
        Some(subject) if (1..=subjects.len()).contains(&subject) => vec![subject],
        Some(subject) => {
            return Err(
                format!("--subject is {subject}, but the dance has subjects 1 and 2").into(),
            );
        }
    };
    if !(1..=dance::MAX_TAKES).contains(&options.takes) {
        return Err(format!(
            "--takes is {}, but a subject dances 1 to {} takes",
            options.takes,
            dance::MAX_TAKES
        )
        .into());
    }
    let mut files = Vec::new();
    for number in chosen {
        for take in 1..=options.takes {
            let performer = subjects[number - 1].take(take).map_err(message)?;
            let data = dance::dance(&performer, options.steps, options.seed).map_err(message)?;
            let text = match options.decimals {
                Some(decimals) => dance::to_csv_rounded(&data, decimals),
                None => dance::to_csv(&data),
            }
            .map_err(message)?;
            let name = if options.takes == 1 {
                format!("subject_{number}.csv")
            } else {
                format!("subject_{number}_take_{take}.csv")
            };
            files.push((name, text.into_bytes()));
        }
    }
    let is_subject = |name: &str| name.starts_with("subject_") && name.ends_with(".csv");
    taskc_runtime::output::write_folder(&options.output, &files, &is_subject)
        .map_err(|error| Failure::Message(error.to_string()))?;
    let written: Vec<PathBuf> = files
        .iter()
        .map(|(name, _)| options.output.join(name))
        .collect();
    print_files(&written, options.format);
    Ok(())
}
