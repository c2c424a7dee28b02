//! Demonstration files: one CSV per demonstration, a header of column names, one row per
//! time step, the frames' poses as columns of the same file (`NAME.p.x` .. `NAME.q.z`).
//! Errors name the file, the row and the column.

use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

use crate::error::FrameError;
use crate::frames::{Frame, FrameKind, FramePoses, Pose, Transform};
use crate::layout::Layout;
use crate::observations::Demonstration;

use crate::caps::MAX_DEMO_FILE_BYTES;
use crate::plan::{Columns, FramePlan, FrameSource, TaskSpec};
use crate::quat::UNIT_TOLERANCE;

/// The largest magnitude a value the task reads (a state, rate or frame column) may have.
///
/// Training sums squares of the values into covariances, to each of whose variances the
/// default regulariser adds 1e-5. A double holds a value of magnitude |x| to within
/// |x| x 2.2e-16, so at 1e12 a deviation from the mean is known to about 2e-4, whose square
/// (5e-8) stays well below the regulariser: rounding cannot make a covariance singular. A
/// hundred times larger, the rounding of the squares passes the regulariser, and from about
/// 1e154 the squares overflow to infinity. Robot data in SI units is far below the bound:
/// 1e12 m is seven times the distance from the Earth to the Sun, and a joint turns a few
/// radians. Columns the task does not read, such as a time stamp, are not bound.
pub const MAX_MAGNITUDE: f64 = 1e12;

#[derive(Clone, Debug, PartialEq, Error)]
pub enum DataError {
    #[error("cannot read {}: {reason}", path.display())]
    Unreadable { path: PathBuf, reason: String },
    #[error("{} holds more than the {MAX_DEMO_FILE_BYTES} bytes a CSV file may have", path.display())]
    TooLarge { path: PathBuf },
    #[error("{} has no rows of data", path.display())]
    Empty { path: PathBuf },
    #[error("{}: the column `{column}` appears twice in the header", path.display())]
    DuplicateColumn { path: PathBuf, column: String },
    #[error("{}: column `{column}` is missing", path.display())]
    MissingColumn { path: PathBuf, column: String },
    #[error("{}, row {row}: {found} values where the header has {expected}", path.display())]
    Ragged {
        path: PathBuf,
        row: usize,
        expected: usize,
        found: usize,
    },
    #[error("{}, row {row}, column `{column}`: `{text}` is not a number", path.display())]
    NotANumber {
        path: PathBuf,
        row: usize,
        column: String,
        text: String,
    },
    #[error("{}, row {row}, column `{column}`: the value is not finite", path.display())]
    NotFinite {
        path: PathBuf,
        row: usize,
        column: String,
    },
    #[error("{}, row {row}, column `{column}`: {value:e} is larger in magnitude than {MAX_MAGNITUDE:e}", path.display())]
    Huge {
        path: PathBuf,
        row: usize,
        column: String,
        value: f64,
    },
    #[error("{}, row {row}: the quaternion in columns `{columns}` has norm {norm:.6}, not 1 (normalise it?)", path.display())]
    NotUnit {
        path: PathBuf,
        row: usize,
        columns: String,
        norm: f64,
    },
    #[error("{}, frame `{frame}`: the pose changes at row {row}, but the frame is not declared `varying`", path.display())]
    VaryingFrame {
        path: PathBuf,
        frame: String,
        row: usize,
    },
    #[error("{}: frame `{frame}` ({} frame) needs the {} columns {}, and {} missing", path.display(), kind.name(), needed.len(), needed.join(", "), if missing.len() == 1 { format!("`{}` is", missing[0]) } else { format!("{} are", missing.join(", ")) })]
    MissingFrameColumns {
        path: PathBuf,
        frame: String,
        kind: FrameKind,
        needed: Vec<String>,
        missing: Vec<String>,
    },
    /// A frame's value that is not one (row 0: the value written in the task).
    #[error("{}, row {row}, frame `{frame}`: {error}", path.display())]
    Frame {
        path: PathBuf,
        frame: String,
        row: usize,
        error: FrameError,
    },
    #[error("{}: {rows} rows are too few to compute derivatives", path.display())]
    TooShort { path: PathBuf, rows: usize },
}

impl DataError {
    /// The code docs/errors.md gives the problem: the compiler reports a demonstration
    /// file's error with the same one, and the Python package raises it for data given as
    /// arrays.
    pub fn code(&self) -> &'static str {
        match self {
            DataError::Unreadable { .. } => "E0202",
            DataError::MissingColumn { .. } => "E0203",
            DataError::Ragged { .. } => "E0204",
            DataError::NotANumber { .. } | DataError::NotFinite { .. } => "E0205",
            DataError::NotUnit { .. } => "E0206",
            DataError::VaryingFrame { .. } => "E0210",
            DataError::Empty { .. } | DataError::TooShort { .. } => "E0211",
            DataError::DuplicateColumn { .. } => "E0212",
            DataError::TooLarge { .. } => "E0213",
            DataError::Huge { .. } => "E0214",
            DataError::MissingFrameColumns { .. } => "E0217",
            DataError::Frame { .. } => "E0218",
        }
    }
}

/// A CSV file read as numbers: the header and the rows.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvTable {
    pub path: PathBuf,
    pub header: Vec<String>,
    /// Row-major values; rows are numbered from 1 after the header in messages.
    pub rows: Vec<Vec<f64>>,
}

impl CsvTable {
    /// Reads a CSV file through the bounded reader: a regular file of at most
    /// [`MAX_DEMO_FILE_BYTES`].
    pub fn read(path: &Path) -> Result<CsvTable, DataError> {
        let text =
            crate::input::read_text(path, MAX_DEMO_FILE_BYTES).map_err(|error| match error {
                crate::input::InputError::TooLarge { .. } => DataError::TooLarge {
                    path: path.to_path_buf(),
                },
                other => DataError::Unreadable {
                    path: path.to_path_buf(),
                    reason: other.to_string(),
                },
            })?;
        CsvTable::parse(path, &text)
    }

    /// Parses the text of a CSV file. Lines that hold nothing but spaces and tabs are
    /// skipped, as empty lines are.
    pub fn parse(path: &Path, text: &str) -> Result<CsvTable, DataError> {
        let text = without_blank_lines(text);
        let mut reader = csv::ReaderBuilder::new()
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let unreadable = |error: csv::Error| DataError::Unreadable {
            path: path.to_path_buf(),
            reason: error.to_string(),
        };
        let header: Vec<String> = reader
            .headers()
            .map_err(unreadable)?
            .iter()
            .map(str::to_string)
            .collect();
        for (index, name) in header.iter().enumerate() {
            if header[..index].contains(name) {
                return Err(DataError::DuplicateColumn {
                    path: path.to_path_buf(),
                    column: name.clone(),
                });
            }
        }
        let mut rows = Vec::new();
        for (index, record) in reader.records().enumerate() {
            let row = index + 1;
            let record = record.map_err(unreadable)?;
            if record.len() != header.len() {
                return Err(DataError::Ragged {
                    path: path.to_path_buf(),
                    row,
                    expected: header.len(),
                    found: record.len(),
                });
            }
            let mut values = Vec::with_capacity(record.len());
            for (text, column) in record.iter().zip(&header) {
                let value: f64 = text.parse().map_err(|_| DataError::NotANumber {
                    path: path.to_path_buf(),
                    row,
                    column: column.clone(),
                    text: text.to_string(),
                })?;
                if !value.is_finite() {
                    return Err(DataError::NotFinite {
                        path: path.to_path_buf(),
                        row,
                        column: column.clone(),
                    });
                }
                values.push(value);
            }
            rows.push(values);
        }
        if rows.is_empty() {
            return Err(DataError::Empty {
                path: path.to_path_buf(),
            });
        }
        Ok(CsvTable {
            path: path.to_path_buf(),
            header,
            rows,
        })
    }

    pub fn column_index(&self, name: &str) -> Result<usize, DataError> {
        self.header
            .iter()
            .position(|column| column == name)
            .ok_or_else(|| DataError::MissingColumn {
                path: self.path.clone(),
                column: name.to_string(),
            })
    }

    /// The values of several columns, one vector per row.
    fn columns(&self, names: &[String]) -> Result<Vec<Vec<f64>>, DataError> {
        let indices: Vec<usize> = names
            .iter()
            .map(|name| self.column_index(name))
            .collect::<Result<_, _>>()?;
        Ok(self
            .rows
            .iter()
            .map(|row| indices.iter().map(|&i| row[i]).collect())
            .collect())
    }
}

/// The text with every line of only spaces and tabs made empty, so that the CSV reader
/// skips it as it skips empty lines. Line breaks are kept, so rows keep their numbers.
fn without_blank_lines(text: &str) -> std::borrow::Cow<'_, str> {
    let is_blank = |line: &str| !line.is_empty() && line.bytes().all(|b| b == b' ' || b == b'\t');
    if !text.split(['\n', '\r']).any(is_blank) {
        return std::borrow::Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len());
    for piece in text.split_inclusive(['\n', '\r']) {
        let line = piece.trim_end_matches(['\n', '\r']);
        let kept = if is_blank(line) {
            &piece[line.len()..]
        } else {
            piece
        };
        out.push_str(kept);
    }
    std::borrow::Cow::Owned(out)
}

/// The first value of the named columns larger in magnitude than [`MAX_MAGNITUDE`], looked
/// for row by row, as an error naming its row and column. Columns the file lacks are left
/// to the reading of the columns, which reports them.
fn check_magnitudes<'a>(
    table: &CsvTable,
    names: impl IntoIterator<Item = &'a String>,
) -> Result<(), DataError> {
    let mut indices: Vec<usize> = names
        .into_iter()
        .filter_map(|name| table.column_index(name).ok())
        .collect();
    indices.sort_unstable();
    indices.dedup();
    for (t, row) in table.rows.iter().enumerate() {
        if let Some(&i) = indices.iter().find(|&&i| row[i].abs() > MAX_MAGNITUDE) {
            return Err(DataError::Huge {
                path: table.path.clone(),
                row: t + 1,
                column: table.header[i].clone(),
                value: row[i],
            });
        }
    }
    Ok(())
}

/// The columns of the frames read from columns.
fn frame_columns(frames: &[FramePlan], layout: &Layout) -> Vec<String> {
    frames
        .iter()
        .filter_map(|frame| frame.columns(layout))
        .flatten()
        .collect()
}

/// Reads a demonstration of the task `spec` describes from a parsed file: the columns of
/// each block (and of its rates, or central differences of its values), and the frames.
///
/// ```
/// use std::path::Path;
/// use taskc_runtime::data::{CsvTable, DataError, demonstration};
/// use taskc_runtime::frames::FrameKind;
/// use taskc_runtime::layout::{Block, Layout, Space};
/// use taskc_runtime::plan::{Columns, FORMAT_VERSION, FramePlan, FrameSource, TaskSpec};
///
/// let layout = Layout::new(vec![Block { name: "x".into(), space: Space::Euclidean(1) }], 1)?;
/// let spec = TaskSpec {
///     version: FORMAT_VERSION,
///     task: "line".into(),
///     dt: 0.5,
///     layout,
///     frames: vec![FramePlan { name: "world".into(), kind: FrameKind::Pose, acts_on: vec![], source: FrameSource::Identity }],
///     columns: Columns { values: vec![vec!["x".into()]], rates: vec![None], clocks: vec![] },
///     inputs: vec![],
///     temporal: taskc_runtime::plan::Temporal::Hsmm,
/// };
/// let table = CsvTable::parse(Path::new("demo_1.csv"), "t,x\n0,0\n0.5,1\n1,2\n")?;
/// let demo = demonstration(&table, &spec)?;
/// // The rates are central differences: 2 per second everywhere on this line.
/// assert_eq!(demo.trajectory.row(1).iter().copied().collect::<Vec<_>>(), [2.0, 2.0, 2.0]);
/// // A column the task reads and the file lacks is an error that names it.
/// let table = CsvTable::parse(Path::new("demo_2.csv"), "t,y\n0,0\n")?;
/// assert!(matches!(demonstration(&table, &spec), Err(DataError::MissingColumn { .. })));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn demonstration(table: &CsvTable, spec: &TaskSpec) -> Result<Demonstration, DataError> {
    read(table, &spec.layout, &spec.columns, &spec.frames, spec.dt)
}

fn read(
    table: &CsvTable,
    layout: &Layout,
    columns: &Columns,
    frame_plans: &[FramePlan],
    dt: f64,
) -> Result<Demonstration, DataError> {
    let rows = table.rows.len();
    let frame_names = frame_columns(frame_plans, layout);
    let read = columns.values.iter().flatten();
    let rates = columns.rates.iter().flatten().flatten();
    check_magnitudes(table, read.chain(rates).chain(&frame_names))?;
    let mut trajectory = DMatrix::zeros(layout.dim(), rows);
    let value_dim = layout.value_dim();
    let segments = layout.segments();
    for segment in segments.iter().filter(|segment| segment.order == 0) {
        let names = &columns.values[segment.block];
        let block = &layout.blocks()[segment.block].name;
        if columns.clocks.contains(block) && names.is_empty() {
            for t in 0..rows {
                trajectory[(segment.offset, t)] = t as f64 * dt;
            }
            continue;
        }
        let values = table.columns(names)?;
        for (t, row) in values.iter().enumerate() {
            if segment.space == crate::layout::Space::Quaternion {
                check_unit(table, t + 1, names, row)?;
            }
            for (c, value) in row.iter().enumerate() {
                trajectory[(segment.offset + c, t)] = *value;
            }
        }
        if layout.derivatives() == 0 {
            continue;
        }
        let rate_offset = value_dim + segment.offset;
        match &columns.rates[segment.block] {
            Some(rate_names) => {
                for (t, row) in table.columns(rate_names)?.iter().enumerate() {
                    for (c, value) in row.iter().enumerate() {
                        trajectory[(rate_offset + c, t)] = *value;
                    }
                }
            }
            None => {
                if rows < 2 {
                    return Err(DataError::TooShort {
                        path: table.path.clone(),
                        rows,
                    });
                }
                for c in 0..segment.space.dim() {
                    let series: Vec<f64> = (0..rows)
                        .map(|t| trajectory[(segment.offset + c, t)])
                        .collect();
                    for (t, rate) in differentiate(&series, dt).into_iter().enumerate() {
                        trajectory[(rate_offset + c, t)] = rate;
                    }
                }
            }
        }
    }
    let frames = frame_plans
        .iter()
        .map(|frame| frame_poses(table, frame, layout))
        .collect::<Result<_, _>>()?;
    Ok(Demonstration { trajectory, frames })
}

/// Central differences inside, one-sided at the ends; zero for a single value, which has no
/// rate to estimate.
pub fn differentiate(series: &[f64], dt: f64) -> Vec<f64> {
    let n = series.len();
    if n < 2 {
        return vec![0.0; n];
    }
    (0..n)
        .map(|t| match t {
            0 => (series[1] - series[0]) / dt,
            _ if t == n - 1 => (series[n - 1] - series[n - 2]) / dt,
            _ => (series[t + 1] - series[t - 1]) / (2.0 * dt),
        })
        .collect()
}

fn check_unit(table: &CsvTable, row: usize, names: &[String], q: &[f64]) -> Result<(), DataError> {
    let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    if (norm - 1.0).abs() > UNIT_TOLERANCE {
        return Err(DataError::NotUnit {
            path: table.path.clone(),
            row,
            columns: names.join(", "),
            norm,
        });
    }
    Ok(())
}

/// The column names of a frame's pose.
pub fn pose_columns(prefix: &str) -> Vec<String> {
    ["p.x", "p.y", "p.z", "q.w", "q.x", "q.y", "q.z"]
        .iter()
        .map(|suffix| format!("{prefix}.{suffix}"))
        .collect()
}

/// The frames' poses from a file that holds them (`taskc run --frames`): one row, or one
/// row per step for frames declared varying.
pub fn frames_of(table: &CsvTable, spec: &TaskSpec) -> Result<Vec<FramePoses>, DataError> {
    check_magnitudes(table, &frame_columns(&spec.frames, &spec.layout))?;
    spec.frames
        .iter()
        .map(|frame| frame_poses(table, frame, &spec.layout))
        .collect()
}

/// The states in a file of state columns (`taskc run --start`), one per row. Rates are read
/// from their columns when the file has them, else computed from the rows, else (one row)
/// zero: a robot at rest.
pub fn states_of(
    table: &CsvTable,
    spec: &TaskSpec,
) -> Result<Vec<nalgebra::DVector<f64>>, DataError> {
    let has_all = |names: &[String]| names.iter().all(|name| table.header.contains(name));
    let mut columns = spec.columns.clone();
    for rates in &mut columns.rates {
        if rates.as_deref().is_some_and(|names| !has_all(names)) {
            *rates = None;
        }
    }
    // One row is repeated, so that rates computed by differences are zero (at rest) while
    // the rate columns the file has are read.
    let mut table = table.clone();
    let single = table.rows.len() == 1;
    if single {
        table.rows.push(table.rows[0].clone());
    }
    let demo = read(&table, &spec.layout, &columns, &[], spec.dt)?;
    let count = if single { 1 } else { demo.trajectory.ncols() };
    Ok(demo
        .trajectory
        .columns(0, count)
        .column_iter()
        .map(|column| column.into_owned())
        .collect())
}

fn frame_poses(
    table: &CsvTable,
    frame: &FramePlan,
    layout: &Layout,
) -> Result<FramePoses, DataError> {
    // The plan was checked (`TaskSpec::check`), so its blocks exist; a hand-built one that
    // names others falls back to the kind's default rather than panicking.
    let acts_on = frame.block_indices(layout).unwrap_or(None);
    let varying = match &frame.source {
        FrameSource::Identity => return Ok(FramePoses::Constant(Frame::identity())),
        FrameSource::Columns { varying, .. } => *varying,
        _ => {
            let transform = frame
                .constant()
                .expect("a constant source")
                .map_err(|error| frame_error(table, frame, 0, error))?;
            return Ok(FramePoses::Constant(Frame::with(transform, acts_on)));
        }
    };
    let names = frame.columns(layout).expect("a source of columns");
    let missing: Vec<String> = names
        .iter()
        .filter(|name| !table.header.contains(name))
        .cloned()
        .collect();
    if !missing.is_empty() {
        return Err(DataError::MissingFrameColumns {
            path: table.path.clone(),
            frame: frame.name.clone(),
            kind: frame.kind,
            needed: names,
            missing,
        });
    }
    let values = table.columns(&names)?;
    let mut frames = Vec::with_capacity(values.len());
    for (t, row) in values.iter().enumerate() {
        if !varying && row != &values[0] {
            return Err(DataError::VaryingFrame {
                path: table.path.clone(),
                frame: frame.name.clone(),
                row: t + 1,
            });
        }
        if t > 0 && !varying {
            continue;
        }
        if frame.kind == FrameKind::Pose {
            check_unit(table, t + 1, &names[3..], &row[3..])?;
        }
        let transform = transform_of(frame.kind, row)
            .map_err(|error| frame_error(table, frame, t + 1, error))?;
        frames.push(Frame::with(transform, acts_on.clone()));
    }
    Ok(if varying {
        FramePoses::Varying(frames)
    } else {
        FramePoses::Constant(frames.swap_remove(0))
    })
}

/// A frame's value from its columns in one row of a file.
fn transform_of(kind: FrameKind, row: &[f64]) -> Result<Transform, FrameError> {
    match kind {
        FrameKind::Pose => Pose::new([row[0], row[1], row[2]], [row[3], row[4], row[5], row[6]])
            .map(Transform::Pose),
        FrameKind::Pose2 => Transform::pose2([row[0], row[1]], row[2]),
        FrameKind::Affine => {
            // `d + d^2` values: b first, then A row by row.
            let d = ((((4 * row.len() + 1) as f64).sqrt() - 1.0) / 2.0).round() as usize;
            let b = DVector::from_column_slice(&row[..d]);
            let a = DMatrix::from_row_slice(d, d, &row[d..]);
            Transform::affine(a, b)
        }
    }
}

fn frame_error(table: &CsvTable, frame: &FramePlan, row: usize, error: FrameError) -> DataError {
    DataError::Frame {
        path: table.path.clone(),
        frame: frame.name.clone(),
        row,
        error,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::{Block, Space};

    #[test]
    fn empty_lines_and_lines_of_spaces_are_skipped() {
        let table = CsvTable::parse(Path::new("t.csv"), "\u{feff}a,b\r1,2\r\n\n3,4\n").unwrap();
        assert_eq!(table.header, ["a", "b"]);
        assert_eq!(table.rows, [[1.0, 2.0], [3.0, 4.0]]);
        // Spaces and tabs alone make no row, before the header, between rows, at the end
        // and before a CR-LF, and the rows after them keep their numbers.
        let text = "  \na,b\n1,2\n \t \r\n3,4\n\t\n5\n";
        let ragged = CsvTable::parse(Path::new("t.csv"), text).unwrap_err();
        assert!(
            matches!(ragged, DataError::Ragged { row: 3, .. }),
            "{ragged}"
        );
        let table = CsvTable::parse(Path::new("t.csv"), "a,b\n1,2\n  \n").unwrap();
        assert_eq!(table.rows, [[1.0, 2.0]]);
        // A field of spaces is still an empty value, not a skipped line.
        assert!(CsvTable::parse(Path::new("t.csv"), "a,b\n1, \n").is_err());
    }

    #[test]
    fn values_the_task_reads_are_bound_and_the_others_are_not() {
        let text =
            format!("t,p.x,p.y,{FRAME}\n1e200,0,0,1,2,3,1,0,0,0\n2e200,0,-2e12,1,2,3,1,0,0,0\n");
        let error = demonstration(&parse(&text).unwrap(), &spec(0.1)).unwrap_err();
        assert_eq!(
            error,
            DataError::Huge {
                path: "d.csv".into(),
                row: 2,
                column: "p.y".into(),
                value: -2e12
            }
        );
        assert_eq!(
            error.to_string(),
            "d.csv, row 2, column `p.y`: -2e12 is larger in magnitude than 1e12"
        );
        let bound = format!("t,p.x,p.y,{FRAME}\n1e200,0,1e12,1,2,3,1,0,0,0\n0,0,0,1,2,3,1,0,0,0\n");
        assert!(demonstration(&parse(&bound).unwrap(), &spec(0.1)).is_ok());
        let frame = format!("p.x,p.y,{FRAME}\n0,0,1e13,2,3,1,0,0,0\n");
        let error = frames_of(&parse(&frame).unwrap(), &spec(0.1)).unwrap_err();
        assert!(
            matches!(&error, DataError::Huge { column, .. } if column == "f.p.x"),
            "{error}"
        );
    }

    fn layout() -> Layout {
        Layout::new(
            vec![Block {
                name: "p".into(),
                space: Space::Euclidean(2),
            }],
            1,
        )
        .unwrap()
    }

    fn spec(dt: f64) -> TaskSpec {
        TaskSpec {
            version: crate::plan::FORMAT_VERSION,
            task: "t".into(),
            dt,
            layout: layout(),
            frames: vec![FramePlan {
                name: "f".into(),
                kind: FrameKind::Pose,
                acts_on: vec![],
                source: FrameSource::Columns {
                    prefix: "f".into(),
                    varying: false,
                },
            }],
            columns: Columns {
                values: vec![vec!["p.x".into(), "p.y".into()]],
                rates: vec![None],
                clocks: vec![],
            },
            inputs: vec![],
            temporal: crate::plan::Temporal::Hsmm,
        }
    }

    fn parse(text: &str) -> Result<CsvTable, DataError> {
        CsvTable::parse(Path::new("d.csv"), text)
    }

    const FRAME: &str = "f.p.x,f.p.y,f.p.z,f.q.w,f.q.x,f.q.y,f.q.z";

    #[test]
    fn reads_values_rates_and_frames() {
        let text =
            format!("p.x,p.y,{FRAME}\n0,0,1,2,3,1,0,0,0\n1,2,1,2,3,1,0,0,0\n2,4,1,2,3,1,0,0,0\n");
        let demo = demonstration(&parse(&text).unwrap(), &spec(0.5)).unwrap();
        assert_eq!(demo.trajectory.column(1).as_slice(), [1.0, 2.0, 2.0, 4.0]);
        let FramePoses::Constant(frame) = &demo.frames[0] else {
            panic!()
        };
        assert_eq!(frame.pose().unwrap().position(), [1.0, 2.0, 3.0]);
    }

    #[test]
    fn errors_name_the_file_row_and_column() {
        let missing = demonstration(&parse("p.x\n1\n").unwrap(), &spec(0.1)).unwrap_err();
        assert_eq!(missing.to_string(), "d.csv: column `p.y` is missing");
        assert_eq!(
            parse("a,b\n1,2\n3\n").unwrap_err().to_string(),
            "d.csv, row 2: 1 values where the header has 2"
        );
        assert_eq!(
            parse("a,b\n1,x\n").unwrap_err().to_string(),
            "d.csv, row 1, column `b`: `x` is not a number"
        );
        assert_eq!(
            parse("a,b\n1,NaN\n").unwrap_err().to_string(),
            "d.csv, row 1, column `b`: the value is not finite"
        );
        assert!(matches!(
            parse("a,a\n1,2\n"),
            Err(DataError::DuplicateColumn { .. })
        ));
        assert!(matches!(parse("a,b\n"), Err(DataError::Empty { .. })));
        let moving = format!("p.x,p.y,{FRAME}\n0,0,1,2,3,1,0,0,0\n0,0,1,2,4,1,0,0,0\n");
        let error = demonstration(&parse(&moving).unwrap(), &spec(0.1)).unwrap_err();
        assert!(
            matches!(error, DataError::VaryingFrame { row: 2, .. }),
            "{error}"
        );
        let not_unit = format!("p.x,p.y,{FRAME}\n0,0,1,2,3,2,0,0,0\n0,0,1,2,3,2,0,0,0\n");
        let error = demonstration(&parse(&not_unit).unwrap(), &spec(0.1)).unwrap_err();
        assert!(error.to_string().contains("normalise it?"), "{error}");
    }

    #[test]
    fn derivatives_are_central_differences() {
        assert_eq!(
            differentiate(&[0.0, 1.0, 4.0, 9.0], 1.0),
            [1.0, 2.0, 4.0, 5.0]
        );
    }
}
