//! Every semantic error the compiler reports, with all of its user-facing text in one place.
//!
//! Each variant notes an input that triggers it. Codes are stable and documented in
//! docs/errors.md.

use taskc_lang::Diagnostic;
use taskc_lang::Span;
use taskc_lang::errors::quote_list;

/// Codes of this crate, in order.
pub const CODES: &[&str] = &[
    "E0101", "E0102", "E0103", "E0104", "E0105", "E0106", "E0107", "E0108", "E0109", "E0110",
    "E0111", "E0112", "E0113", "E0114", "E0115", "E0116", "E0117", "E0118", "E0119", "E0120",
    "E0121", "E0122", "E0123", "E0124",
];

#[derive(Clone, Debug)]
pub enum SemanticError {
    /// A task file without `dt`.
    Missing {
        span: Span,
        what: String,
        within: String,
        example: &'static str,
    },
    /// `dt = 10 m`
    WrongKind {
        span: Span,
        key: String,
        expected: String,
        found: &'static str,
        help: String,
    },
    /// `dt = 0.1`
    MissingUnit {
        span: Span,
        key: String,
        expected: String,
        examples: String,
    },
    /// `alpha = 1.5`
    OutOfRange {
        span: Span,
        key: String,
        value: String,
        range: String,
        help: Option<String>,
    },
    /// `k = 7.5`
    NotInteger {
        span: Span,
        key: String,
        value: String,
        help: String,
    },
    /// `position = [1, 2] m` for an R3 block.
    WrongLength {
        span: Span,
        key: String,
        expected: String,
        found: String,
    },
    /// `limits { positon = ... }` or `max = baxter.jont_max`
    UnknownName {
        span: Span,
        what: &'static str,
        name: String,
        suggestion: Option<String>,
        known: Vec<String>,
    },
    /// A frame named like a state block.
    Clash {
        first: Span,
        second: Span,
        name: String,
        first_what: &'static str,
        second_what: &'static str,
    },
    /// `orientation = SO3`
    UnknownSpace {
        span: Span,
        written: String,
        suggestion: Option<String>,
    },
    /// `quat` and `rpy` in one frame.
    Conflict {
        first: Span,
        second: Span,
        first_key: String,
        second_key: String,
    },
    /// `min = 1 m, max = 0.5 m`
    EmptyRange {
        min: Span,
        max: Span,
        key: String,
        coordinate: Option<usize>,
        low: String,
        high: String,
    },
    /// `train = [1, 2]`, `test = [2, 3]`
    ListedTwice {
        first: Span,
        second: Span,
        index: u64,
        first_list: &'static str,
        second_list: &'static str,
    },
    /// `quat = [1, 1, 0, 0]`
    NotUnit {
        span: Span,
        norm: f64,
        normalised: String,
    },
    /// `use "missing.task" as lib`
    Unreadable {
        span: Span,
        path: String,
        reason: String,
    },
    /// `let a = b` and `let b = a`, or two files that use each other.
    Cycle {
        span: Span,
        what: String,
        help: &'static str,
    },
    /// `limits { position = { max = 1 m } }` with `rate_limits { position = { max = 1 rad/s } }`
    MixedFamilies {
        first: Span,
        second: Span,
        block: String,
        first_family: &'static str,
        second_family: &'static str,
    },
    /// `position = [0, 0, 0] m` in a frame with `from = columns`.
    DoesNotApply {
        span: Span,
        key: String,
        because: String,
        help: String,
    },
    /// A 65th frame, or `use` nested 9 files deep.
    /// `kind = pose` with `acts_on = [position]` where `position = R2`.
    CannotActOn {
        span: Span,
        frame: String,
        kind: &'static str,
        what: &'static str,
        block: String,
        space: String,
        help: String,
    },
    /// A frame whose kind acts on none of the state's blocks, or `acts_on = []`.
    ActsOnNothing {
        span: Span,
        frame: String,
        kind: &'static str,
        what: &'static str,
        help: String,
    },
    /// `input = [...]` naming a block that cannot be an input, or a clock that is not one.
    BadInput {
        span: Span,
        reason: String,
        help: String,
    },
    /// A reproduction the task cannot make: `gmr` without inputs, `lqt` without a
    /// temporal model.
    Reproduction {
        span: Span,
        reason: String,
        help: String,
    },
    /// `acts_on` naming an input.
    InputActedOn {
        span: Span,
        frame: String,
        block: String,
    },
    /// An affine frame whose `A` is not invertible.
    Singular {
        span: Span,
        frame: String,
        condition: f64,
    },
    OverLimit {
        span: Span,
        what: String,
        help: String,
    },
}

impl SemanticError {
    pub fn into_diagnostic(self) -> Diagnostic {
        match self {
            SemanticError::Missing {
                span,
                what,
                within,
                example,
            } => Diagnostic::error("E0101", format!("{within} needs {what}"))
                .with_label(span, format!("{what} is missing here"))
                .with_help(format!("add it, for example `{example}`")),
            SemanticError::WrongKind {
                span,
                key,
                expected,
                found,
                help,
            } => Diagnostic::error(
                "E0102",
                format!("`{key}` must be {expected}, but this is {found}"),
            )
            .with_label(span, format!("this is {found}"))
            .with_help(help),
            SemanticError::MissingUnit {
                span,
                key,
                expected,
                examples,
            } => Diagnostic::error(
                "E0103",
                format!("`{key}` is {expected}, and this number has no unit"),
            )
            .with_label(span, "which unit?")
            .with_help(format!("add its unit: {examples}")),
            SemanticError::OutOfRange {
                span,
                key,
                value,
                range,
                help,
            } => {
                let diagnostic = Diagnostic::error(
                    "E0104",
                    format!("`{key}` is {value}, but it must be {range}"),
                )
                .with_label(span, format!("must be {range}"));
                match help {
                    Some(help) => diagnostic.with_help(help),
                    None => diagnostic,
                }
            }
            SemanticError::NotInteger {
                span,
                key,
                value,
                help,
            } => Diagnostic::error(
                "E0105",
                format!("`{key}` must be a whole number, but it is {value}"),
            )
            .with_label(span, "not a whole number")
            .with_help(help),
            SemanticError::WrongLength {
                span,
                key,
                expected,
                found,
            } => Diagnostic::error(
                "E0106",
                format!("`{key}` needs {expected}, but this is {found}"),
            )
            .with_label(span, found)
            .with_help(format!("give {expected}")),
            SemanticError::UnknownName {
                span,
                what,
                name,
                suggestion,
                known,
            } => {
                let help = match (suggestion, known.is_empty()) {
                    (Some(suggestion), _) => format!("did you mean `{suggestion}`?"),
                    (None, true) => format!("no {what} is declared"),
                    (None, false) => {
                        let known: Vec<&str> = known.iter().map(String::as_str).collect();
                        format!("the {what}s are {}", quote_list(&known))
                    }
                };
                Diagnostic::error("E0107", format!("there is no {what} `{name}`"))
                    .with_label(span, format!("unknown {what}"))
                    .with_help(help)
            }
            SemanticError::Clash {
                first,
                second,
                name,
                first_what,
                second_what,
            } => Diagnostic::error(
                "E0108",
                format!("`{name}` names both a {first_what} and a {second_what}"),
            )
            .with_label(second, format!("the {second_what}"))
            .with_label(first, format!("the {first_what}"))
            .with_help("rename one of them: their demonstration columns would be confused"),
            SemanticError::UnknownSpace {
                span,
                written,
                suggestion,
            } => {
                let help = match suggestion {
                    Some(space) => format!("did you mean `{space}`?"),
                    None => "a block is `R1`, `R2`, `R3`, ... (Euclidean) or `quat` (unit quaternion w, x, y, z)".to_string(),
                };
                Diagnostic::error("E0109", format!("`{written}` is not a space I know"))
                    .with_label(span, "unknown space")
                    .with_help(help)
            }
            SemanticError::Conflict {
                first,
                second,
                first_key,
                second_key,
            } => Diagnostic::error(
                "E0110",
                format!("`{first_key}` and `{second_key}` cannot be given together"),
            )
            .with_label(second, format!("`{second_key}` given here"))
            .with_label(first, format!("`{first_key}` given here"))
            .with_help("keep one of the two"),
            SemanticError::EmptyRange {
                min,
                max,
                key,
                coordinate,
                low,
                high,
            } => {
                let which = match coordinate {
                    Some(index) => format!(" for coordinate {}", index + 1),
                    None => String::new(),
                };
                Diagnostic::error(
                    "E0111",
                    format!("the limits of `{key}` leave no room{which}: min {low} is not below max {high}"),
                )
                .with_label(min, "min")
                .with_label(max, "max")
                .with_help("make min smaller than max, or swap them")
            }
            SemanticError::ListedTwice {
                first,
                second,
                index,
                first_list,
                second_list,
            } => {
                let message = if first_list == second_list {
                    format!("demonstration {index} is listed twice in `{first_list}`")
                } else {
                    format!("demonstration {index} is in both `{first_list}` and `{second_list}`")
                };
                Diagnostic::error("E0112", message)
                    .with_label(second, format!("in `{second_list}`"))
                    .with_label(first, format!("in `{first_list}`"))
                    .with_help("a demonstration is used for training or for testing, once")
            }
            SemanticError::NotUnit {
                span,
                norm,
                normalised,
            } => Diagnostic::error(
                "E0113",
                format!("this quaternion has norm {norm:.6}, not 1"),
            )
            .with_label(span, "not a unit quaternion")
            .with_help(format!("normalise it: `{normalised}`")),
            SemanticError::Unreadable { span, path, reason } => {
                Diagnostic::error("E0114", format!("I cannot read `{path}`: {reason}"))
                    .with_label(span, "used here")
                    .with_help("paths are relative to the file that uses them")
            }
            SemanticError::Cycle { span, what, help } => {
                Diagnostic::error("E0115", format!("{what} depends on itself"))
                    .with_label(span, "this leads back here")
                    .with_help(help)
            }
            SemanticError::MixedFamilies {
                first,
                second,
                block,
                first_family,
                second_family,
            } => Diagnostic::error(
                "E0116",
                format!(
                    "the limits of block `{block}` mix {first_family} and {second_family} units"
                ),
            )
            .with_label(second, second_family)
            .with_label(first, first_family)
            .with_help("a block is measured in metres or in radians, not both"),
            SemanticError::DoesNotApply {
                span,
                key,
                because,
                help,
            } => Diagnostic::error("E0117", format!("`{key}` does not apply here: {because}"))
                .with_label(span, "has no effect")
                .with_help(help),
            SemanticError::CannotActOn {
                span,
                frame,
                kind,
                what,
                block,
                space,
                help,
            } => Diagnostic::error(
                "E0119",
                format!("frame `{frame}` cannot act on block `{block}`: a {kind} frame acts on {what}, and `{block}` is {space}"),
            )
            .with_label(span, format!("`{block}` is {space}"))
            .with_help(help),
            SemanticError::ActsOnNothing {
                span,
                frame,
                kind,
                what,
                help,
            } => Diagnostic::error(
                "E0120",
                format!("frame `{frame}` acts on no block: a {kind} frame acts on {what}, and the state has none it is asked to act on"),
            )
            .with_label(span, "acts on nothing")
            .with_help(help),
            SemanticError::BadInput { span, reason, help } => {
                Diagnostic::error("E0122", format!("this cannot be an input: {reason}"))
                    .with_label(span, "not an input")
                    .with_help(help)
            }
            SemanticError::Reproduction { span, reason, help } => {
                Diagnostic::error("E0123", format!("the task cannot be reproduced so: {reason}"))
                    .with_label(span, "this reproduction")
                    .with_help(help)
            }
            SemanticError::InputActedOn { span, frame, block } => Diagnostic::error(
                "E0124",
                format!("frame `{frame}` cannot act on `{block}`: it is an input, and inputs pass through every frame"),
            )
            .with_label(span, "an input")
            .with_help(format!("leave `{block}` out of `acts_on`: frames act on what is reproduced, and the regression conditions on the input as it is")),
            SemanticError::Singular {
                span,
                frame,
                condition,
            } => Diagnostic::error(
                "E0121",
                if condition.is_finite() {
                    format!("the A of frame `{frame}` is not invertible: its condition number is {condition:.3e}, above {:.0e}", taskc_runtime::caps::MAX_CONDITION)
                } else {
                    format!("the A of frame `{frame}` is singular")
                },
            )
            .with_label(span, "not invertible")
            .with_help("an affine frame maps local coordinates to the world and back, so A must be invertible: check the matrix (it is written row by row)"),
            SemanticError::OverLimit { span, what, help } => {
                Diagnostic::error("E0118", format!("this is over taskc's limit: {what}"))
                    .with_label(span, "over the limit")
                    .with_help(help)
            }
        }
    }
}

/// Codes of the data-dependent checks of the lowering, in order.
pub const DATA_CODES: &[&str] = &[
    "E0201", "E0202", "E0203", "E0204", "E0205", "E0206", "E0207", "E0208", "E0209", "E0210",
    "E0211", "E0212", "E0213", "E0214", "E0215", "E0216", "E0217", "E0218",
];

/// What the lowering finds wrong once it reads the demonstrations. Errors inside a
/// demonstration file point into that file; the others point into the task file.
#[derive(Clone, Debug)]
pub enum DataError {
    /// `files = "demos/*.csv"` where there is no such file.
    NoFiles {
        span: Span,
        pattern: String,
        reason: String,
        help: String,
    },
    /// A demonstration that cannot be read, or a match of the pattern that is not a regular
    /// file (a dangling symbolic link, a FIFO, a device), in one or more files.
    Unreadable {
        span: Span,
        paths: Vec<String>,
        reason: String,
    },
    /// `columns { position = [x, y, z] }` and files without `z`.
    MissingColumn {
        span: Span,
        paths: Vec<String>,
        column: String,
        needed_by: String,
        help: String,
    },
    /// A frame read from columns, and files without some of them: all of them named.
    MissingFrameColumns {
        span: Span,
        paths: Vec<String>,
        /// `1 of the 7 columns of frame `goal`: `goal.q.w``.
        what: String,
        /// `a pose frame read from columns needs 7`.
        label: String,
        help: String,
    },
    /// A frame value in a row that is not one (an affine A that is not invertible).
    FrameValue {
        span: Span,
        path: String,
        frame: String,
        row: usize,
        reason: String,
    },
    /// A row with fewer values than the header.
    Ragged {
        span: Span,
        path: String,
        row: usize,
        expected: usize,
        found: usize,
    },
    /// `nan`, `inf` or text where a number belongs; the help says what to write instead.
    NotANumber {
        span: Span,
        path: String,
        row: usize,
        column: String,
        text: String,
        help: String,
    },
    /// A quaternion of norm 1.2 in a demonstration.
    NotUnit {
        span: Span,
        path: String,
        row: usize,
        columns: String,
        norm: f64,
    },
    /// `test = [9]` with eight demonstrations.
    SplitOutOfRange {
        span: Span,
        list: &'static str,
        number: usize,
        count: usize,
    },
    /// `test` lists every demonstration.
    NoTraining { span: Span, count: usize },
    /// `k = 500` for 400 training datapoints.
    TooManyComponents {
        span: Span,
        k: usize,
        reason: String,
        help: String,
    },
    /// `horizon = 1000 s` for ten-second demonstrations.
    Absurd {
        span: Span,
        key: &'static str,
        reason: String,
        help: String,
    },
    /// A frame's pose changes between rows, and the frame is not `varying`.
    VaryingFrame {
        span: Span,
        path: String,
        frame: String,
        row: usize,
    },
    /// An empty file, or one row when rates must be computed.
    TooShort {
        span: Span,
        path: String,
        reason: String,
    },
    /// `x,y,x` in a header.
    DuplicateColumn {
        span: Span,
        path: String,
        column: String,
    },
    /// More work or memory than taskc allows.
    Resource {
        span: Span,
        what: String,
        help: String,
    },
    /// `x = 1e200` in a column the task reads.
    Huge {
        span: Span,
        path: String,
        row: usize,
        column: String,
        text: String,
    },
    /// `dt = 0.1 s` for files whose time column steps by 0.05 s.
    TimeStep {
        span: Span,
        paths: Vec<String>,
        column: String,
        /// The median step, as it is shown.
        step: String,
        dt: f64,
        help: String,
    },
    /// A time column that does not increase from one row to the next.
    TimeNotIncreasing {
        span: Span,
        path: String,
        row: usize,
        column: String,
    },
    /// Files that are not numbered 1 to N by their names: no number, a number twice, a gap.
    Numbering {
        span: Span,
        message: String,
        label: String,
        help: String,
    },
}

impl DataError {
    pub fn into_diagnostic(self) -> Diagnostic {
        match self {
            DataError::NoFiles {
                span,
                pattern,
                reason,
                help,
            } => Diagnostic::error("E0201", format!("no demonstration matches `{pattern}`: {reason}"))
                .with_label(span, "matches no file")
                .with_help(help),
            DataError::Unreadable {
                span,
                paths,
                reason,
            } => {
                let what = if paths.len() == 1 { "demonstration" } else { "demonstrations" };
                Diagnostic::error("E0202", format!("I cannot read the {what} {}: {reason}", name_files(&paths)))
                    .with_label(span, "matched by this pattern")
                    .with_help("a demonstration is a regular file of CSV text in UTF-8 that you may read: convert, fix or replace it, or narrow the pattern so that it does not match it")
            }
            DataError::MissingColumn {
                span,
                paths,
                column,
                needed_by,
                help,
            } => {
                let has = if paths.len() == 1 { "has" } else { "have" };
                Diagnostic::error("E0203", format!("{} {has} no column `{column}`", name_files(&paths)))
                    .with_label(span, format!("{needed_by} needs `{column}`"))
                    .with_help(help)
            }
            DataError::MissingFrameColumns {
                span,
                paths,
                what,
                label,
                help,
            } => {
                let has = if paths.len() == 1 { "lacks" } else { "lack" };
                Diagnostic::error("E0217", format!("{} {has} {what}", name_files(&paths)))
                    .with_label(span, label)
                    .with_help(help)
            }
            DataError::FrameValue {
                span,
                path,
                frame,
                row,
                reason,
            } => Diagnostic::error("E0218", format!("`{path}`, row {row}: frame `{frame}`: {reason}"))
                .with_label(span, "this row")
                .with_help("an affine frame's A must be invertible at every row: check the columns `NAME.A.r.c` (row r, column c)"),
            DataError::Ragged {
                span,
                path,
                row,
                expected,
                found,
            } => Diagnostic::error(
                "E0204",
                format!("row {row} of `{path}` has {found} values, but the header names {expected} columns"),
            )
            .with_label(span, format!("{found} values"))
            .with_help("every row needs one value per column: fix or remove this row"),
            DataError::NotANumber {
                span,
                path,
                row,
                column,
                text,
                help,
            } => Diagnostic::error(
                "E0205",
                format!("row {row} of `{path}`, column `{column}`: `{text}` is not a finite number"),
            )
            .with_label(span, "not a finite number")
            .with_help(help),
            DataError::NotUnit {
                span,
                path,
                row,
                columns,
                norm,
            } => Diagnostic::error(
                "E0206",
                format!("row {row} of `{path}`: the quaternion ({columns}) has norm {norm:.6}, not 1"),
            )
            .with_label(span, format!("norm {norm:.6}"))
            .with_help(format!(
                "normalise it? Divide the four values by {norm:.6}; quaternion columns must be unit to within {}",
                taskc_runtime::quat::UNIT_TOLERANCE
            )),
            DataError::SplitOutOfRange {
                span,
                list,
                number,
                count,
            } => Diagnostic::error(
                "E0207",
                format!("`{list}` names demonstration {number}, but the pattern matches {count}"),
            )
            .with_label(span, format!("there is no demonstration {number}"))
            .with_help(format!("demonstrations are numbered by the last number in their file names (`demo_3.csv` is demonstration 3), and these are 1 to {count}")),
            DataError::NoTraining { span, count } => Diagnostic::error(
                "E0207",
                format!("all {count} demonstrations are in `test`: none is left to train on"),
            )
            .with_label(span, "every demonstration is here")
            .with_help("move some demonstrations to `train`, or add more files"),
            DataError::TooManyComponents {
                span,
                k,
                reason,
                help,
            } => Diagnostic::error("E0208", format!("K = {k} is more than the training data supports: {reason}"))
                .with_label(span, "too many components")
                .with_help(help),
            DataError::Absurd {
                span,
                key,
                reason,
                help,
            } => Diagnostic::error("E0209", format!("`{key}` {reason}"))
                .with_label(span, "out of proportion to the demonstrations")
                .with_help(help),
            DataError::VaryingFrame {
                span,
                path,
                frame,
                row,
            } => Diagnostic::error(
                "E0210",
                format!("the pose of frame `{frame}` changes at row {row} of `{path}`"),
            )
            .with_label(span, "differs from row 1")
            .with_help(format!(
                "a frame is constant over a demonstration unless declared so: write `varying = true` in frame `{frame}`"
            )),
            DataError::TooShort { span, path, reason } => {
                Diagnostic::error("E0211", format!("`{path}` is too short: {reason}"))
                    .with_label(span, "here")
                    .with_help("record a longer demonstration, or leave this file out of the pattern")
            }
            DataError::DuplicateColumn { span, path, column } => Diagnostic::error(
                "E0212",
                format!("`{path}` names the column `{column}` twice"),
            )
            .with_label(span, "second time")
            .with_help("give every column its own name"),
            DataError::Resource { span, what, help } => {
                Diagnostic::error("E0213", format!("this task needs too much: {what}"))
                    .with_label(span, "over taskc's limit")
                    .with_help(help)
            }
            DataError::Huge {
                span,
                path,
                row,
                column,
                text,
            } => {
                let bound = taskc_runtime::data::MAX_MAGNITUDE;
                Diagnostic::error(
                    "E0214",
                    format!("row {row} of `{path}`, column `{column}`: `{text}` is larger in magnitude than {bound:e}"),
                )
                .with_label(span, format!("beyond ±{bound:e}"))
                .with_help(format!("the values a task reads must be within ±{bound:e}, beyond which training loses the precision it needs: check the units of the column, or fix the value"))
            }
            DataError::TimeStep {
                span,
                paths,
                column,
                step,
                dt,
                help,
            } => {
                let steps = if paths.len() == 1 { "steps" } else { "step" };
                Diagnostic::error(
                    "E0215",
                    format!("the time column `{column}` of {} {steps} by {step} s, but `dt` is {dt} s", name_files(&paths)),
                )
                .with_label(span, format!("the rows are {step} s apart"))
                .with_help(help)
            }
            DataError::TimeNotIncreasing {
                span,
                path,
                row,
                column,
            } => Diagnostic::error(
                "E0215",
                format!("row {row} of `{path}`: the time column `{column}` does not increase"),
            )
            .with_label(span, "not after the row before")
            .with_help(format!("the rows of a demonstration are consecutive steps in time: sort the rows, remove the repeated ones, or rename `{column}` if it does not hold the time")),
            DataError::Numbering {
                span,
                message,
                label,
                help,
            } => Diagnostic::error("E0216", message)
                .with_label(span, label)
                .with_help(help),
        }
    }
}

/// Files named in a message: one as it is; up to three, or two and how many more, by their
/// names and the folder they share, if they share one.
pub(crate) fn name_files(paths: &[String]) -> String {
    let parent = |path: &String| std::path::Path::new(path).parent().map(|p| p.to_path_buf());
    let folder = parent(&paths[0]).filter(|folder| {
        !folder.as_os_str().is_empty()
            && paths
                .iter()
                .all(|path| parent(path).as_ref() == Some(folder))
    });
    if paths.len() == 1 {
        return format!("`{}`", paths[0]);
    }
    let name = |path: &String| match &folder {
        Some(_) => std::path::Path::new(path)
            .file_name()
            .map_or(path.clone(), |name| name.to_string_lossy().to_string()),
        None => path.clone(),
    };
    let shown = if paths.len() <= 3 { paths.len() } else { 2 };
    let names: Vec<String> = paths[..shown]
        .iter()
        .map(|path| format!("`{}`", name(path)))
        .collect();
    let listed = if shown < paths.len() {
        format!("{} and {} more", names.join(", "), paths.len() - shown)
    } else {
        let (last, rest) = names.split_last().expect("two or more");
        format!("{} and {last}", rest.join(", "))
    };
    match folder {
        Some(folder) => format!("{listed} in `{}`", folder.display()),
        None => listed,
    }
}
