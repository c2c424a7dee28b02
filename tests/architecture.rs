//! docs/architecture.md stays true to the code: every path it names exists, every
//! `file::function` of its equation table is a function of that file, and the layering it
//! states holds in the `use` lines: no import cycle between the runtime's modules, `plan`
//! importing nothing numerical, `skill` nothing of the simulator, the simulator nothing of
//! the evaluation layer.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn architecture() -> String {
    std::fs::read_to_string("docs/architecture.md").expect("docs/architecture.md")
}

/// The text between backticks on every line.
fn quoted(text: &str) -> Vec<String> {
    text.lines()
        .flat_map(|line| {
            line.split('`')
                .enumerate()
                .filter(|(i, _)| i % 2 == 1)
                .map(|(_, part)| part.to_string())
                .collect::<Vec<_>>()
        })
        .collect()
}

/// A quoted item that names a file or folder of the repository: it starts with one of the
/// workspace's top-level folders.
fn is_path(item: &str) -> bool {
    let roots = [
        "src/",
        "lang/",
        "compiler/",
        "runtime/",
        "sim/",
        "eval/",
        "serve/",
        "tests/",
        "docs/",
        "fuzz/",
    ];
    roots.iter().any(|root| item.starts_with(root)) && !item.contains(' ')
}

#[test]
fn every_path_and_function_the_document_names_exists() {
    let mut checked = 0;
    for item in quoted(&architecture()) {
        if !is_path(&item) {
            continue;
        }
        let (path, function) = match item.split_once("::") {
            Some((path, function)) => (path.to_string(), Some(function.to_string())),
            None => (item.clone(), None),
        };
        assert!(
            Path::new(&path).exists(),
            "docs/architecture.md names {path}, which does not exist"
        );
        if let Some(function) = function {
            let text = std::fs::read_to_string(&path).unwrap();
            assert!(
                text.contains(&format!("fn {function}("))
                    || text.contains(&format!("fn {function}<")),
                "docs/architecture.md names {path}::{function}, which is not a function there"
            );
        }
        checked += 1;
    }
    assert!(
        checked > 60,
        "only {checked} paths found: is the document's form changed?"
    );
}

#[test]
fn every_crate_of_the_workspace_has_a_section() {
    let text = architecture();
    let manifest = std::fs::read_to_string("Cargo.toml").unwrap();
    let members = manifest
        .lines()
        .find(|line| line.starts_with("members"))
        .expect("a members line");
    for member in members.split('"').skip(1).step_by(2) {
        assert!(
            text.contains(&format!("## `{member}/`")),
            "docs/architecture.md has no section for {member}/"
        );
    }
}

/// The code of a Rust file without its `#[cfg(test)]` module and its comments.
fn code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let text = match text.find("#[cfg(test)]") {
        Some(at) => &text[..at],
        None => &text,
    };
    text.lines()
        .filter(|line| !line.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            out.extend(rust_files(&path));
        } else if path.extension().is_some_and(|ext| ext == "rs") {
            out.push(path);
        }
    }
    out
}

/// The runtime's modules (the first component of a path under `runtime/src/`) and the
/// modules each imports through `crate::`.
fn runtime_imports() -> BTreeMap<String, BTreeSet<String>> {
    let root = Path::new("runtime/src");
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for path in rust_files(root) {
        let relative = path.strip_prefix(root).unwrap();
        let module = relative
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy()
            .trim_end_matches(".rs")
            .to_string();
        if module == "lib" {
            continue;
        }
        let text = code(&path);
        let entry = graph.entry(module.clone()).or_default();
        for (at, _) in text.match_indices("crate::") {
            let rest = &text[at + "crate::".len()..];
            let names: Vec<&str> = if let Some(group) = rest.strip_prefix('{') {
                group[..group.find('}').unwrap_or(group.len())]
                    .split(',')
                    .map(|name| name.trim().split("::").next().unwrap_or(""))
                    .collect()
            } else {
                vec![
                    rest.split(|c: char| !(c.is_alphanumeric() || c == '_'))
                        .next()
                        .unwrap_or(""),
                ]
            };
            for name in names {
                if !name.is_empty() && name != module {
                    entry.insert(name.to_string());
                }
            }
        }
    }
    graph
}

/// A cycle of the graph, if it has one (depth-first search with colours).
fn cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        node: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(node.to_string(), 1);
        stack.push(node.to_string());
        for next in graph.get(node).into_iter().flatten() {
            match state.get(next.as_str()).copied().unwrap_or(0) {
                1 => {
                    let start = stack.iter().position(|n| n == next).unwrap();
                    let mut found = stack[start..].to_vec();
                    found.push(next.clone());
                    return Some(found);
                }
                0 => {
                    if let Some(found) = visit(next, graph, state, stack) {
                        return Some(found);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(node.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for node in graph.keys() {
        if state.get(node.as_str()).copied().unwrap_or(0) == 0 {
            let mut stack = Vec::new();
            if let Some(found) = visit(node, graph, &mut state, &mut stack) {
                return Some(found);
            }
        }
    }
    None
}

#[test]
fn the_runtime_modules_import_each_other_without_a_cycle() {
    let graph = runtime_imports();
    assert!(graph.contains_key("skill") && graph["skill"].contains("hsmm"));
    assert_eq!(
        cycle(&graph),
        None,
        "an import cycle between runtime modules"
    );
    // The search finds a cycle when there is one.
    let mut looped = graph.clone();
    looped
        .entry("caps".to_string())
        .or_default()
        .insert("skill".to_string());
    assert!(cycle(&looped).is_some());
}

#[test]
fn the_plan_imports_nothing_numerical() {
    let graph = runtime_imports();
    let numerical = [
        "dense", "em", "gmm", "hmm", "hsmm", "kernels", "kmeans", "lqt", "pog", "skill",
    ];
    for module in [
        "plan",
        "layout",
        "frames",
        "error",
        "caps",
        "data",
        "observations",
    ] {
        let imports = graph.get(module).cloned().unwrap_or_default();
        for name in numerical {
            assert!(
                !imports.contains(name),
                "runtime::{module} imports runtime::{name}"
            );
        }
    }
}

#[test]
fn skill_knows_nothing_of_the_simulator_and_the_simulator_nothing_of_evaluation() {
    let runtime: String = rust_files(Path::new("runtime/src"))
        .iter()
        .map(|path| code(path))
        .collect();
    assert!(!runtime.contains("taskc_sim") && !runtime.contains("taskc_eval"));
    let sim: String = rust_files(Path::new("sim/src"))
        .iter()
        .map(|path| code(path))
        .collect();
    assert!(!sim.contains("taskc_eval"));
    for manifest in ["runtime/Cargo.toml", "sim/Cargo.toml"] {
        let text = std::fs::read_to_string(manifest).unwrap();
        assert!(
            !text.contains("taskc-eval"),
            "{manifest} depends on taskc-eval"
        );
    }
    let sim_manifest: String = std::fs::read_to_string("sim/Cargo.toml")
        .unwrap()
        .lines()
        .filter(|line| !line.trim_start().starts_with('#'))
        .collect::<Vec<_>>()
        .join("\n");
    assert!(sim_manifest.contains("default-features = false"));
    for heavy in ["faer", "rayon", "osqp"] {
        assert!(
            !sim_manifest.contains(heavy),
            "sim/Cargo.toml names {heavy}"
        );
    }
    // The scenes do not import their teacher.
    for scene in ["sim/src/valve.rs", "sim/src/pick_place.rs"] {
        assert!(
            !code(Path::new(scene)).contains("crate::teacher"),
            "{scene}"
        );
    }
}
