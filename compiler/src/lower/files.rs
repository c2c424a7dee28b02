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
    let escaped = glob::Pattern::escape(&dir.to_string_lossy());
    let full = if escaped.is_empty() {
        demos.files.clone()
    } else {
        format!("{escaped}/{}", demos.files)
    };
    let entries = glob::glob(&full).map_err(|error| {
        no_files(
            format!("it is not a valid pattern ({})", error.msg),
            "use `*` for any characters in a name, `?` for one, `[0-9]` for a set".to_string(),
        )
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .filter(|path| path.is_file())
        .map(|path| normalize_path(&path))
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
            what: format!(
                "the pattern matches {} files, more than {MAX_FILES}",
                files.len()
            ),
            help: "narrow the pattern to the demonstrations of this task".to_string(),
        });
    }
    files.sort_by(|a, b| natural_order(&a.to_string_lossy(), &b.to_string_lossy()));
    Ok(files)
}

/// What the folder of a pattern holds, to help a user see why it matched nothing.
fn nearby(looked: &Path) -> String {
    let relative = "the pattern is relative to the task file's folder";
    let Some(dir) = looked.parent() else {
        return relative.to_string();
    };
    let Ok(entries) = std::fs::read_dir(if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    }) else {
        return format!("{relative}, and there is no folder `{}`", dir.display());
    };
    let mut names: Vec<String> = entries
        .filter_map(Result::ok)
        .map(|entry| entry.file_name().to_string_lossy().to_string())
        .filter(|name| !name.starts_with('.'))
        .collect();
    names.sort_by(|a, b| natural_order(a, b));
    match names.len() {
        0 => format!("{relative}; `{}` is empty", dir.display()),
        n => {
            let shown: Vec<String> = names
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
                dir.display(),
                shown.join(", ")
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
