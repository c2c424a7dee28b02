//! Finding the demonstration files of a task: its pattern, resolved next to the task file,
//! the matches in natural order (`demo_2` before `demo_10`), numbered from 1.

use std::cmp::Ordering;
use std::path::{Path, PathBuf};

use crate::errors::DataError;
use crate::source::normalize_path;
use crate::task::Demos;

/// The most files a pattern may match.
pub const MAX_FILES: usize = 10_000;

/// The files `demos.files` matches, seen from the task file at `task_path`.
pub fn find(task_path: &Path, demos: &Demos) -> Result<Vec<PathBuf>, DataError> {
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
        no_files(
            format!("it is not a valid pattern ({})", error.msg),
            "use `*` for any characters in a name, `?` for one, `[0-9]` for a set".to_string(),
        )
    })?;
    // One more than allowed is enough to refuse: a pattern like `/**/*` is not walked to
    // its end.
    let mut files: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .filter(|path| path.is_file())
        .map(|path| normalize_path(&path))
        .take(MAX_FILES + 1)
        .collect();
    if files.is_empty() {
        let looked = normalize_path(&dir.join(&demos.files));
        return Err(no_files(
            format!("no file matches `{}`", looked.display()),
            nearby(&looked),
        ));
    }
    if files.len() > MAX_FILES {
        return Err(DataError::Resource {
            span: demos.files_span,
            what: format!("the pattern matches more than {MAX_FILES} files"),
            help: "narrow the pattern to the demonstrations of this task".to_string(),
        });
    }
    files.sort_by(|a, b| natural_order(&a.to_string_lossy(), &b.to_string_lossy()));
    // `s*/../demo_*.csv` reaches each file once per folder: a file is one demonstration.
    files.dedup();
    Ok(files)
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
        assert!(matches!(
            find(&task, &demos("none_*.csv")),
            Err(DataError::NoFiles { .. })
        ));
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
