//! Finding the demonstration files of a task: its pattern, resolved next to the task file,
//! and numbering the matches by their names.
//!
//! A demonstration's number is the last run of ASCII digits in its file name without the
//! extension (`demo_3.csv` and `demo_03.csv` are 3, `take2_run10.csv` is 10). Every match
//! must have a number, no two the same, and the numbers of N matches must be 1 to N. A
//! pattern without wildcards names one file, which is demonstration 1 whatever its name.
//! Numbers come from names rather than from the order of the matches, so that a file that
//! goes missing cannot renumber the others and change the split without a word.

use std::cmp::Ordering;
use std::path::{Path, PathBuf};

use crate::errors::{DataError, name_files};
use crate::source::normalize_path;
use crate::task::Demos;

/// The most files a pattern may match.
pub const MAX_FILES: usize = 10_000;

/// The most numbers a message about missing demonstrations lists.
const MAX_LISTED: usize = 8;

/// The files `demos.files` matches, seen from the task file at `task_path`, in natural
/// order. Folders are left out; any other match that is not a regular file (a dangling
/// symbolic link, a loop of links, a FIFO, a device) is an error naming it.
pub fn find(task_path: &Path, demos: &Demos) -> Result<Vec<PathBuf>, Vec<DataError>> {
    let dir = task_path.parent().unwrap_or(Path::new(""));
    let no_files = |reason: String, help: String| DataError::NoFiles {
        span: demos.files_span,
        pattern: demos.files.clone(),
        reason,
        help,
    };
    // A relative pattern is read from the task file's folder, whose name may itself hold
    // characters that mean something to a pattern.
    let full = if Path::new(&demos.files).is_absolute() || dir.as_os_str().is_empty() {
        demos.files.clone()
    } else {
        format!(
            "{}/{}",
            glob::Pattern::escape(&dir.to_string_lossy()),
            demos.files
        )
    };
    let entries = glob::glob(&full).map_err(|error| {
        vec![no_files(
            format!("it is not a valid pattern ({})", error.msg),
            "use `*` for any characters in a name, `?` for one, `[0-9]` for a set".to_string(),
        )]
    })?;
    let mut files = Vec::new();
    let mut bad = Vec::new();
    // One more than allowed is enough to refuse: a pattern like `/**/*` is not walked to
    // its end.
    for entry in entries {
        if files.len() + bad.len() > MAX_FILES {
            break;
        }
        match entry {
            Ok(path) => match kind(&path) {
                Kind::Regular => files.push(normalize_path(&path)),
                Kind::Folder => {}
                Kind::Bad(reason) => bad.push((normalize_path(&path), reason)),
            },
            Err(error) => bad.push((
                normalize_path(error.path()),
                format!(
                    "it is a folder that cannot be listed ({})",
                    taskc_runtime::input::without_error_number(error.error()).to_lowercase()
                ),
            )),
        }
    }
    if files.len() + bad.len() > MAX_FILES {
        return Err(vec![DataError::Resource {
            span: demos.files_span,
            what: format!("the pattern matches more than {MAX_FILES} files"),
            help: "narrow the pattern to the demonstrations of this task".to_string(),
        }]);
    }
    if !bad.is_empty() {
        return Err(unreadable(demos, bad));
    }
    if files.is_empty() {
        let looked = normalize_path(&dir.join(&demos.files));
        return Err(vec![no_files(
            format!("no file matches `{}`", looked.display()),
            nearby(&looked),
        )]);
    }
    files.sort_by(|a, b| natural_order(&a.to_string_lossy(), &b.to_string_lossy()));
    // `s*/../demo_*.csv` reaches each file once per folder: a file is one demonstration.
    files.dedup();
    Ok(files)
}

/// What a match of the pattern is.
enum Kind {
    Regular,
    Folder,
    /// Not a file taskc reads, and why in words.
    Bad(String),
}

fn kind(path: &Path) -> Kind {
    match std::fs::metadata(path) {
        Ok(meta) if meta.is_file() => Kind::Regular,
        Ok(meta) if meta.is_dir() => Kind::Folder,
        Ok(meta) => {
            let kind = taskc_runtime::input::irregular_kind(&meta.file_type());
            Kind::Bad(format!(
                "it is {}, not a regular file",
                kind.unwrap_or("not a regular file")
            ))
        }
        // The match exists, since the pattern found it: a link that leads nowhere.
        Err(error) if error.kind() == std::io::ErrorKind::NotFound => {
            Kind::Bad("it is a symbolic link whose target does not exist".to_string())
        }
        Err(error) => Kind::Bad(taskc_runtime::input::InputError::from(error).to_string()),
    }
}

/// One error per reason, naming the files it applies to, in natural order.
fn unreadable(demos: &Demos, mut bad: Vec<(PathBuf, String)>) -> Vec<DataError> {
    bad.sort_by(|a, b| natural_order(&a.0.to_string_lossy(), &b.0.to_string_lossy()));
    let mut errors: Vec<DataError> = Vec::new();
    for (path, reason) in bad {
        let shown = path.display().to_string();
        let same = errors.iter_mut().find_map(|error| match error {
            DataError::Unreadable {
                paths, reason: r, ..
            } if *r == reason => Some(paths),
            _ => None,
        });
        match same {
            Some(paths) => paths.push(shown),
            None => errors.push(DataError::Unreadable {
                span: demos.files_span,
                paths: vec![shown],
                reason,
            }),
        }
    }
    errors
}

/// How demonstrations are numbered, for the help of the errors about it.
const RULE: &str = "demonstrations are numbered by the last number in their file names (`demo_3.csv` is demonstration 3)";

/// The matches ordered by their numbers, which must be 1 to N: see the module's
/// documentation.
pub fn number(demos: &Demos, files: Vec<PathBuf>) -> Result<Vec<PathBuf>, Vec<DataError>> {
    if !has_wildcards(&demos.files) && files.len() == 1 {
        return Ok(files);
    }
    let mut numbered = Vec::with_capacity(files.len());
    let mut unnumbered = Vec::new();
    for path in files {
        match demo_number(&path) {
            Some(number) => numbered.push((number, path)),
            None => unnumbered.push(path.display().to_string()),
        }
    }
    if !unnumbered.is_empty() {
        return Err(vec![no_number(demos, &unnumbered)]);
    }
    // A stable sort: files of the same number stay in natural order, for the message.
    numbered.sort_by_key(|(number, _)| *number);
    let twice = same_numbers(demos, &numbered);
    if !twice.is_empty() {
        return Err(twice);
    }
    if numbered
        .iter()
        .enumerate()
        .any(|(index, (number, _))| *number != index + 1)
    {
        return Err(vec![gap(demos, &numbered)]);
    }
    Ok(numbered.into_iter().map(|(_, path)| path).collect())
}

/// Whether a pattern can match more than the one path it spells.
fn has_wildcards(pattern: &str) -> bool {
    pattern.contains(['*', '?', '['])
}

/// The last run of ASCII digits in a file's name without its extension; a run too long
/// for a number counts as the largest number.
pub fn demo_number(path: &Path) -> Option<usize> {
    let stem = path.file_stem()?.to_string_lossy();
    let end = stem.rfind(|c: char| c.is_ascii_digit())? + 1;
    let start = stem[..end]
        .rfind(|c: char| !c.is_ascii_digit())
        .map_or(0, |before| before + 1);
    Some(stem[start..end].parse().unwrap_or(usize::MAX))
}

fn numbering(demos: &Demos, message: String, label: String, help: String) -> DataError {
    DataError::Numbering {
        span: demos.files_span,
        message,
        label,
        help,
    }
}

fn no_number(demos: &Demos, paths: &[String]) -> DataError {
    let one = paths.len() == 1;
    let (has, names, them) = if one {
        ("has", "its name", "it")
    } else {
        ("have", "their names", "them")
    };
    numbering(
        demos,
        format!("{} {has} no number in {names}", name_files(paths)),
        "matches files without a number".to_string(),
        format!(
            "{RULE}: put a number in {names}, or narrow the pattern so that it does not match {them}"
        ),
    )
}

/// One error for each number that more than one file has.
fn same_numbers(demos: &Demos, numbered: &[(usize, PathBuf)]) -> Vec<DataError> {
    numbered
        .chunk_by(|a, b| a.0 == b.0)
        .filter(|group| group.len() > 1)
        .map(|group| {
            let number = group[0].0;
            let paths: Vec<String> = group
                .iter()
                .map(|(_, path)| path.display().to_string())
                .collect();
            let both = if paths.len() == 2 { "both" } else { "all" };
            numbering(
                demos,
                format!("{} are {both} demonstration {number}", name_files(&paths)),
                format!("matches {} files numbered {number}", paths.len()),
                format!("{RULE}: rename the files so that each has its own number, or narrow the pattern so that it matches one of them"),
            )
        })
        .collect()
}

/// The error for distinct numbers that are not 1 to N: which are missing, and which files
/// are numbered beyond.
fn gap(demos: &Demos, numbered: &[(usize, PathBuf)]) -> DataError {
    let count = numbered.len();
    let present: Vec<usize> = numbered.iter().map(|(number, _)| *number).collect();
    let missing: Vec<usize> = (1..=count)
        .filter(|number| present.binary_search(number).is_err())
        .collect();
    let outside: Vec<String> = numbered
        .iter()
        .filter(|(number, _)| *number == 0 || *number > count)
        .map(|(number, path)| format!("`{}` is {number}", file_name(path)))
        .collect();
    let no = if missing.len() == 1 {
        "there is no demonstration"
    } else {
        "there are no demonstrations"
    };
    numbering(
        demos,
        format!(
            "the pattern matches {count} demonstrations, but {no} {}",
            ranges(&missing)
        ),
        format!("{count} files, not numbered 1 to {count}"),
        format!(
            "{RULE}, and the numbers of {count} files must be 1 to {count}, but {}: rename the files, or narrow the pattern",
            list_some(&outside)
        ),
    )
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |name| name.to_string_lossy().to_string(),
    )
}

/// Sorted numbers as runs: `2, 4 to 6 and 9`, the first few of them.
fn ranges(numbers: &[usize]) -> String {
    let runs: Vec<String> = numbers
        .chunk_by(|a, b| b - a == 1)
        .map(|run| match run {
            [one] => one.to_string(),
            [first, second] => format!("{first}, {second}"),
            [first, .., last] => format!("{first} to {last}"),
            [] => unreachable!("a run is never empty"),
        })
        .collect();
    list_some(&runs)
}

/// Up to [`MAX_LISTED`] items joined as in a sentence, and how many more.
fn list_some(items: &[String]) -> String {
    if items.len() > MAX_LISTED {
        let shown = items[..MAX_LISTED - 1].join(", ");
        return format!("{shown} and {} more", items.len() - (MAX_LISTED - 1));
    }
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

/// What the folder of a pattern holds, to help a user see why it matched nothing.
fn nearby(looked: &Path) -> String {
    let relative = "the pattern is relative to the task file's folder";
    // The deepest folder of the pattern that is a plain name, not a pattern itself.
    let dir: PathBuf = looked
        .parent()
        .map(|parent| {
            parent
                .components()
                .take_while(|part| !part.as_os_str().to_string_lossy().contains(['*', '?', '[']))
                .collect()
        })
        .unwrap_or_default();
    let shown = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir.as_path()
    };
    let Ok(entries) = std::fs::read_dir(shown) else {
        return format!("{relative}, and there is no folder `{}`", shown.display());
    };
    let mut names: Vec<String> = entries
        .filter_map(Result::ok)
        .map(|entry| entry.file_name().to_string_lossy().to_string())
        .filter(|name| !name.starts_with('.'))
        .collect();
    names.sort_by(|a, b| natural_order(a, b));
    match names.len() {
        0 => format!("{relative}; `{}` is empty", shown.display()),
        n => {
            let listed: Vec<String> = names
                .iter()
                .take(5)
                .map(|name| format!("`{name}`"))
                .collect();
            let more = if n > 5 {
                format!(" and {} more", n - 5)
            } else {
                String::new()
            };
            format!(
                "{relative}; `{}` holds {}{more}",
                shown.display(),
                listed.join(", ")
            )
        }
    }
}

/// Orders names as people count: runs of digits compare as numbers.
pub fn natural_order(a: &str, b: &str) -> Ordering {
    let (mut a, mut b) = (a, b);
    loop {
        match (a.chars().next(), b.chars().next()) {
            (None, None) => return Ordering::Equal,
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some(x), Some(y)) if x.is_ascii_digit() && y.is_ascii_digit() => {
                let (da, ra) = split_digits(a);
                let (db, rb) = split_digits(b);
                let (ta, tb) = (da.trim_start_matches('0'), db.trim_start_matches('0'));
                let order = ta
                    .len()
                    .cmp(&tb.len())
                    .then(ta.cmp(tb))
                    .then(da.len().cmp(&db.len()));
                if order != Ordering::Equal {
                    return order;
                }
                (a, b) = (ra, rb);
            }
            (Some(x), Some(y)) => {
                if x != y {
                    return x.cmp(&y);
                }
                (a, b) = (&a[x.len_utf8()..], &b[y.len_utf8()..]);
            }
        }
    }
}

fn split_digits(text: &str) -> (&str, &str) {
    let end = text
        .find(|c: char| !c.is_ascii_digit())
        .unwrap_or(text.len());
    text.split_at(end)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demos(pattern: &str) -> Demos {
        Demos {
            files: pattern.to_string(),
            files_span: taskc_lang::Span::new(0, 0),
            train: None,
            test: Vec::new(),
        }
    }

    #[test]
    fn patterns_resolve_next_to_the_task_or_as_written_when_absolute() {
        let dir = tempfile::tempdir().unwrap();
        for name in ["demo_10.csv", "demo_2.csv", "s1/x", "s2/x"] {
            let path = dir.path().join(name);
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(&path, "a\n1\n").unwrap();
        }
        let task = dir.path().join("task.task");
        let names = |files: Vec<PathBuf>| -> Vec<String> {
            files
                .iter()
                .map(|f| f.file_name().unwrap().to_string_lossy().to_string())
                .collect()
        };
        assert_eq!(
            names(find(&task, &demos("demo_*.csv")).unwrap()),
            ["demo_2.csv", "demo_10.csv"]
        );
        // Reached through two folders, each file is still one demonstration.
        assert_eq!(
            names(find(&task, &demos("s*/../demo_*.csv")).unwrap()).len(),
            2
        );
        let absolute = format!("{}/demo_*.csv", dir.path().display());
        let elsewhere = Path::new("elsewhere/task.task");
        assert_eq!(names(find(elsewhere, &demos(&absolute)).unwrap()).len(), 2);
        let none = find(&task, &demos("none_*.csv")).unwrap_err();
        assert!(matches!(none[..], [DataError::NoFiles { .. }]), "{none:?}");
        // Folders that the pattern matches are not demonstrations, and no error.
        assert_eq!(names(find(&task, &demos("*")).unwrap()).len(), 2);
    }

    fn paths(names: &[&str]) -> Vec<PathBuf> {
        names
            .iter()
            .map(|name| PathBuf::from(format!("d/{name}")))
            .collect()
    }

    fn numbered(pattern: &str, names: &[&str]) -> Result<Vec<String>, Vec<String>> {
        let shown = |error: DataError| error.into_diagnostic();
        number(&demos(pattern), paths(names))
            .map(|files| files.iter().map(|f| file_name(f)).collect())
            .map_err(|errors| {
                errors
                    .into_iter()
                    .map(|error| {
                        let diagnostic = shown(error);
                        format!(
                            "{} | {}",
                            diagnostic.message,
                            diagnostic.help.unwrap_or_default()
                        )
                    })
                    .collect()
            })
    }

    #[test]
    fn a_demonstration_is_numbered_by_the_last_number_in_its_name() {
        let number = |name: &str| demo_number(Path::new(name));
        assert_eq!(number("d/demo_3.csv"), Some(3));
        assert_eq!(number("demo_03.csv"), Some(3));
        assert_eq!(number("take2_run10.csv"), Some(10));
        assert_eq!(number("s1/demo.csv"), None);
        assert_eq!(number("run7"), Some(7));
        assert_eq!(number("demo_3.v2.csv"), Some(2));
        assert_eq!(number("demo_99999999999999999999999.csv"), Some(usize::MAX));
        // Ordered by number, not by name: `b_1` is demonstration 1.
        assert_eq!(
            numbered("*.csv", &["a_2.csv", "b_1.csv", "c_3.csv"]),
            Ok(vec!["b_1.csv".into(), "a_2.csv".into(), "c_3.csv".into()])
        );
        // A pattern without wildcards names demonstration 1, whatever its name.
        assert_eq!(
            numbered("recording.csv", &["recording.csv"]),
            Ok(vec!["recording.csv".into()])
        );
        assert_eq!(
            numbered("take_7.csv", &["take_7.csv"]),
            Ok(vec!["take_7.csv".into()])
        );
    }

    #[test]
    fn numbers_that_are_not_1_to_n_are_errors_naming_the_files() {
        let gap = numbered("demo_*.csv", &["demo_1.csv", "demo_2.csv", "demo_4.csv"]).unwrap_err();
        assert_eq!(gap.len(), 1);
        assert!(
            gap[0].starts_with(
                "the pattern matches 3 demonstrations, but there is no demonstration 3 |"
            ),
            "{gap:?}"
        );
        assert!(gap[0].contains("`demo_4.csv` is 4"), "{gap:?}");
        let from_zero = numbered("demo_*.csv", &["demo_0.csv", "demo_1.csv"]).unwrap_err();
        assert!(
            from_zero[0].contains("no demonstration 2")
                && from_zero[0].contains("`demo_0.csv` is 0"),
            "{from_zero:?}"
        );
        let stamps = numbered(
            "*.csv",
            &["run_20240101.csv", "run_20240102.csv", "run_20240103.csv"],
        )
        .unwrap_err();
        assert!(
            stamps[0].contains("no demonstrations 1 to 3 |"),
            "{stamps:?}"
        );
        let twice = numbered(
            "demo_*.csv",
            &[
                "demo_1.csv",
                "demo_2.csv",
                "demo_02.csv",
                "demo_3.csv",
                "demo_3b.csv",
            ],
        )
        .unwrap_err();
        assert_eq!(twice.len(), 2, "{twice:?}");
        assert!(
            twice[0].starts_with("`demo_2.csv` and `demo_02.csv` in `d` are both demonstration 2"),
            "{twice:?}"
        );
        assert!(
            twice[1].contains("`demo_3.csv` and `demo_3b.csv`"),
            "{twice:?}"
        );
        let unnumbered = numbered("*.csv", &["demo_1.csv", "notes.csv"]).unwrap_err();
        assert!(
            unnumbered[0].starts_with("`d/notes.csv` has no number in its name |"),
            "{unnumbered:?}"
        );
        // A single match of a pattern with wildcards is numbered like any other.
        assert!(numbered("demo_*.csv", &["demo_2.csv"]).is_err());
    }

    #[test]
    fn missing_numbers_are_listed_as_runs() {
        assert_eq!(ranges(&[3]), "3");
        assert_eq!(ranges(&[2, 4, 5, 6, 9]), "2, 4 to 6 and 9");
        assert_eq!(ranges(&[1, 2, 5]), "1, 2 and 5");
        let many: Vec<usize> = (1..40).step_by(2).collect();
        assert_eq!(ranges(&many), "1, 3, 5, 7, 9, 11, 13 and 13 more");
    }

    #[cfg(unix)]
    #[test]
    fn a_match_that_is_not_a_regular_file_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("demo_1.csv"), "a\n1\n").unwrap();
        std::fs::create_dir(dir.path().join("demo_9.csv")).unwrap();
        let link = |target: &str, name: &str| {
            std::os::unix::fs::symlink(dir.path().join(target), dir.path().join(name)).unwrap()
        };
        link("gone_1.csv", "demo_2.csv");
        link("gone_2.csv", "demo_3.csv");
        link("demo_4.csv", "demo_4.csv");
        let fifo = dir.path().join("demo_5.csv");
        let made = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap();
        assert!(made.success());
        let task = dir.path().join("task.task");
        let errors = find(&task, &demos("demo_*.csv")).unwrap_err();
        let found: Vec<(Vec<String>, String)> = errors
            .into_iter()
            .map(|error| match error {
                DataError::Unreadable { paths, reason, .. } => (
                    paths.iter().map(|p| file_name(Path::new(p))).collect(),
                    reason,
                ),
                other => panic!("{other:?}"),
            })
            .collect();
        let dangling = "it is a symbolic link whose target does not exist".to_string();
        assert_eq!(
            found[0],
            (vec!["demo_2.csv".into(), "demo_3.csv".into()], dangling)
        );
        assert_eq!(found[1].0, ["demo_4.csv"]);
        assert!(
            found[1].1.to_lowercase().contains("symbolic links"),
            "{found:?}"
        );
        assert_eq!(
            found[2],
            (
                vec!["demo_5.csv".into()],
                "it is a FIFO (named pipe), not a regular file".into()
            )
        );
        assert_eq!(found.len(), 3);
    }

    #[test]
    fn numbers_in_names_sort_as_numbers() {
        let mut names = vec![
            "demo_10.csv",
            "demo_2.csv",
            "demo_1.csv",
            "demo_02.csv",
            "a.csv",
        ];
        names.sort_by(|a, b| natural_order(a, b));
        assert_eq!(
            names,
            [
                "a.csv",
                "demo_1.csv",
                "demo_2.csv",
                "demo_02.csv",
                "demo_10.csv"
            ]
        );
    }

    #[test]
    fn natural_order_is_a_total_order_on_distinct_names() {
        let names = ["x1", "x01", "x001", "x1a", "x1b", "x10", "y", "x"];
        for a in names {
            for b in names {
                assert_eq!(
                    natural_order(a, b),
                    natural_order(b, a).reverse(),
                    "{a} {b}"
                );
                assert_eq!(natural_order(a, b) == Ordering::Equal, a == b, "{a} {b}");
            }
        }
    }
}
