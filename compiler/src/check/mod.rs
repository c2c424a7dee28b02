//! The first checking phase: everything that can be known from the task file and the files
//! it uses, without reading any demonstration.

mod controller;
mod demos;
mod frames;
mod inputs;
mod layout;
pub(crate) mod model;
mod scene;
pub mod scope;
pub mod values;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use taskc_lang::{Entry, Span, Table, Value};

use crate::errors::SemanticError;
use crate::source::{
    FileDiagnostic, FileId, Loader, SourceFile, parse_file, resolve_relative, syntax_of,
};
use crate::task::{Controller, Task};
use scope::Scope;
use values::{Checker, Dim};

/// The outcome of checking one task file.
#[derive(Debug)]
pub struct Compilation {
    /// Every file read, the checked one first.
    pub files: Vec<SourceFile>,
    /// Diagnostics of every file, in file order and then source order.
    pub diagnostics: Vec<FileDiagnostic>,
    /// The checked task, when the file is a task (not a library) and has no errors.
    pub task: Option<Task>,
    /// Diagnostics left out of `diagnostics`, per file: past
    /// [`MAX_DIAGNOSTICS_PER_FILE`](crate::MAX_DIAGNOSTICS_PER_FILE) a file's diagnostics
    /// are only counted.
    pub omitted: Vec<(FileId, usize)>,
}

impl Compilation {
    pub fn has_errors(&self) -> bool {
        self.diagnostics
            .iter()
            .any(|diagnostic| diagnostic.diagnostic.is_error())
    }

    pub fn file(&self, id: FileId) -> &SourceFile {
        &self.files[id.0]
    }

    /// Keeps the first [`MAX_DIAGNOSTICS_PER_FILE`](crate::MAX_DIAGNOSTICS_PER_FILE)
    /// diagnostics of each file (they are in file order, then source order) and counts the
    /// rest.
    pub fn cap_diagnostics(&mut self) {
        let mut kept: Vec<FileDiagnostic> = Vec::with_capacity(self.diagnostics.len());
        let mut omitted: Vec<(FileId, usize)> = Vec::new();
        let mut in_file = 0;
        for item in self.diagnostics.drain(..) {
            if kept.last().is_none_or(|last| last.file != item.file) {
                in_file = 0;
            }
            if in_file < crate::MAX_DIAGNOSTICS_PER_FILE {
                in_file += 1;
                kept.push(item);
                continue;
            }
            match omitted.last_mut() {
                Some((file, count)) if *file == item.file => *count += 1,
                _ => omitted.push((item.file, 1)),
            }
        }
        self.diagnostics = kept;
        for (file, count) in omitted {
            match self.omitted.iter_mut().find(|(known, _)| *known == file) {
                Some((_, total)) => *total += count,
                None => self.omitted.push((file, count)),
            }
        }
    }
}

/// The file to check could not be read at all.
#[derive(Debug)]
pub struct LoadError {
    pub path: PathBuf,
    pub error: crate::source::InputError,
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot read {}: {}", self.path.display(), self.error)
    }
}

impl std::error::Error for LoadError {}

/// Checks the task file at `path` and every file it uses.
pub fn check_path(path: &Path, loader: &dyn Loader) -> Result<Compilation, LoadError> {
    let path = crate::source::normalize_path(path);
    let text = loader.read(&path).map_err(|error| LoadError {
        path: path.clone(),
        error,
    })?;
    let mut session = Session {
        loader,
        files: Vec::new(),
        diagnostics: Vec::new(),
        libraries: HashMap::new(),
        loading: Vec::new(),
    };
    let file = session.add_file(path.clone(), text);
    let parsed = parse_file(&session.files[file.0]);
    session.push_all(file, parsed.diagnostics);
    session.loading.push(path.clone());
    let scope = session.scope_of(file, &parsed.ast);
    let mut checker = Checker {
        file,
        scope: &scope,
        diagnostics: &mut session.diagnostics,
    };
    let task = if is_library(&parsed.ast) {
        None
    } else {
        check_task(&mut checker, &parsed.ast, &path)
    };
    let mut diagnostics = session.diagnostics;
    diagnostics
        .sort_by_key(|diagnostic| (diagnostic.file, diagnostic.diagnostic.primary_span().start));
    let failed = diagnostics.iter().any(|item| item.diagnostic.is_error());
    let mut compilation = Compilation {
        files: session.files,
        diagnostics,
        task: if failed { None } else { task },
        omitted: Vec::new(),
    };
    compilation.cap_diagnostics();
    Ok(compilation)
}

/// A file with nothing but `use` and `let` is a library of constants, not a task.
fn is_library(ast: &Table) -> bool {
    ast.entries
        .iter()
        .all(|entry| matches!(entry.key.node.as_str(), "use" | "let"))
}

struct Session<'l> {
    loader: &'l dyn Loader,
    files: Vec<SourceFile>,
    diagnostics: Vec<FileDiagnostic>,
    /// Libraries already loaded, by path: a file used twice is read once.
    libraries: HashMap<PathBuf, Rc<Scope>>,
    /// The chain of files being loaded, to find files that use themselves.
    loading: Vec<PathBuf>,
}

/// How deep `use` may nest: a task, its robot, and a few shared layers. The chain is
/// followed by recursion, and the limit keeps a chain of thousands of files from
/// overflowing the stack.
pub const MAX_USE_DEPTH: usize = 8;
/// The most task files one compilation reads, each at most a mebibyte.
pub const MAX_FILES: usize = 64;

impl Session<'_> {
    /// Why one more used file would be too many, if it would.
    fn over_use_limits(&self) -> Option<String> {
        if self.loading.len() > MAX_USE_DEPTH {
            return Some(format!("`use` nests more than {MAX_USE_DEPTH} files deep"));
        }
        if self.files.len() >= MAX_FILES {
            return Some(format!("the task uses more than {MAX_FILES} files"));
        }
        None
    }

    fn add_file(&mut self, path: PathBuf, text: String) -> FileId {
        let syntax = Some(syntax_of(&path));
        self.files.push(SourceFile { path, text, syntax });
        FileId(self.files.len() - 1)
    }

    fn push_all(&mut self, file: FileId, diagnostics: Vec<taskc_lang::Diagnostic>) {
        self.diagnostics.extend(
            diagnostics
                .into_iter()
                .map(|diagnostic| FileDiagnostic { file, diagnostic }),
        );
    }

    fn report(&mut self, file: FileId, error: SemanticError) {
        self.diagnostics.push(FileDiagnostic {
            file,
            diagnostic: error.into_diagnostic(),
        });
    }

    /// The constants and namespaces visible in a file.
    fn scope_of(&mut self, file: FileId, ast: &Table) -> Scope {
        let mut scope = Scope::default();
        if let Some(uses) = ast.table("use") {
            for entry in &uses.entries {
                if let Some(library) = self.use_library(file, entry) {
                    scope.namespaces.push((entry.key.node.clone(), library));
                }
            }
        }
        if let Some(lets) = ast.table("let") {
            let mut checker = Checker {
                file,
                scope: &scope,
                diagnostics: &mut self.diagnostics,
            };
            let constants = resolve_constants(&mut checker, lets);
            scope.set_constants(constants);
        }
        scope
    }

    fn use_library(&mut self, from: FileId, entry: &Entry) -> Option<Rc<Scope>> {
        let Value::Str(relative) = &entry.value.node else {
            return None;
        };
        let path = resolve_relative(&self.files[from.0].path, relative);
        if let Some(start) = self.loading.iter().position(|loading| *loading == path) {
            let chain: Vec<String> = self.loading[start..]
                .iter()
                .chain(std::iter::once(&path))
                .map(|step| format!("`{}`", step.display()))
                .collect();
            let what = format!(
                "`{}` (it uses {})",
                path.display(),
                chain[1..].join(", which uses ")
            );
            let help =
                "remove one of the `use` lines, or move what both files need into a third file";
            self.report(
                from,
                SemanticError::Cycle {
                    span: entry.value.span,
                    what,
                    help,
                },
            );
            return None;
        }
        if let Some(library) = self.libraries.get(&path) {
            return Some(library.clone());
        }
        if let Some(what) = self.over_use_limits() {
            self.report(
                from,
                SemanticError::OverLimit {
                    span: entry.value.span,
                    what,
                    help: format!(
                        "keep shared constants in at most {MAX_USE_DEPTH} levels of `use` and {MAX_FILES} files: move them into fewer libraries"
                    ),
                },
            );
            return None;
        }
        let text = match self.loader.read(&path) {
            Ok(text) => text,
            Err(error) => {
                let reason = error.to_string();
                let shown = path.display().to_string();
                self.report(
                    from,
                    SemanticError::Unreadable {
                        span: entry.value.span,
                        path: shown,
                        reason,
                    },
                );
                return None;
            }
        };
        let file = self.add_file(path.clone(), text);
        let parsed = parse_file(&self.files[file.0]);
        self.push_all(file, parsed.diagnostics);
        self.loading.push(path.clone());
        let library = Rc::new(self.scope_of(file, &parsed.ast));
        self.loading.pop();
        self.libraries.insert(path, library.clone());
        Some(library)
    }
}

/// Resolves the `let` constants of a file in order of dependency, reporting cycles.
///
/// A constant depends on at most one other (`let a = b`), so the dependencies form chains.
/// Each chain is followed with a loop rather than by recursion, so that a file of thousands
/// of constants naming each other cannot overflow the stack, and every constant is looked
/// up by name in a map, so that the whole takes time linear in the number of constants.
fn resolve_constants(checker: &mut Checker<'_>, lets: &Table) -> Vec<(String, scope::Quantity)> {
    #[derive(Clone, Copy, PartialEq)]
    enum State {
        Pending,
        Visiting,
        Done,
    }
    let mut position: HashMap<&str, usize> = HashMap::with_capacity(lets.entries.len());
    for (index, entry) in lets.entries.iter().enumerate() {
        position.entry(entry.key.node.as_str()).or_insert(index);
    }
    let target = |index: usize| match &lets.entries[index].value.node {
        Value::Name(name) if !name.contains('.') => position.get(name.as_str()).copied(),
        _ => None,
    };
    let count = lets.entries.len();
    let mut states = vec![State::Pending; count];
    let mut resolved: Vec<Option<scope::Quantity>> = vec![None; count];
    let mut chain = Vec::new();
    for first in 0..count {
        chain.clear();
        let mut current = first;
        loop {
            match states[current] {
                State::Done => break,
                State::Visiting => {
                    let entry = &lets.entries[current];
                    checker.report(SemanticError::Cycle {
                        span: entry.value.span,
                        what: format!("the constant `{}`", entry.key.node),
                        help: "write one of the values out instead of naming the other constant",
                    });
                    break;
                }
                State::Pending => {
                    states[current] = State::Visiting;
                    chain.push(current);
                    match target(current) {
                        Some(next) => current = next,
                        None => break,
                    }
                }
            }
        }
        // The end of the chain first: each constant takes the value of the one it names.
        for &index in chain.iter().rev() {
            let entry = &lets.entries[index];
            resolved[index] = match target(index) {
                Some(next) => resolved[next].clone().map(|quantity| scope::Quantity {
                    span: entry.value.span,
                    unit_span: None,
                    ..quantity
                }),
                None => checker.resolve(&entry.value),
            };
            states[index] = State::Done;
        }
    }
    lets.entries
        .iter()
        .zip(resolved)
        .filter_map(|(entry, quantity)| Some((entry.key.node.clone(), quantity?)))
        .collect()
}

/// Where a missing key is reported: on the table's key, or at the start of the file.
#[derive(Clone, Copy)]
pub(crate) struct Place<'a> {
    pub span: Span,
    pub within: &'a str,
    /// The table was partly dropped after an error: its missing keys are not reported.
    pub recovered: bool,
}

impl Checker<'_> {
    /// The entry `key` of `table`, reporting it missing when it is required.
    pub(crate) fn required<'t>(
        &mut self,
        table: &'t Table,
        key: &str,
        place: Place<'_>,
        example: &'static str,
    ) -> Option<&'t Entry> {
        let entry = table.get(key);
        if entry.is_none() && !place.recovered {
            self.report(SemanticError::Missing {
                span: place.span,
                what: format!("`{key}`"),
                within: place.within.to_string(),
                example,
            });
        }
        entry
    }
}

fn check_task(checker: &mut Checker<'_>, ast: &Table, path: &Path) -> Option<Task> {
    let root = Place {
        span: ast
            .get("task")
            .map_or(Span::default(), |entry| entry.key.span),
        within: "the task file",
        recovered: ast.recovered,
    };
    let name = checker
        .required(ast, "task", root, "task my_task")
        .and_then(|entry| checker.name(entry).map(str::to_string));
    let dt = checker
        .required(ast, "dt", root, "dt = 0.1 s")
        .and_then(|entry| {
            let (low, high) = model::DT_RANGE;
            checker.scalar_in(entry, Dim::Of(crate::units::Kind::Time), low, high)
        });
    let derivatives = match ast.get("derivatives") {
        Some(entry) => checker
            .count(entry, Dim::Plain, 0, 1)
            .map(|order| order as usize),
        None => Some(1),
    };
    let layout = layout::check(checker, ast, root, derivatives.unwrap_or(1));
    let inputs = inputs::check(checker, ast, layout.as_deref(), derivatives.unwrap_or(1));
    let input_names = inputs
        .as_ref()
        .map_or(&[][..], |(names, _)| names.as_slice());
    let frames = frames::check(checker, ast, root, layout.as_deref(), input_names);
    let demos = demos::check(checker, ast, root);
    let model = model::check(checker, ast, root, dt);
    let controller = match ast.get("controller") {
        Some(entry) => controller::check(checker, entry, dt, layout.as_deref()),
        None => Some(Controller::default()),
    };
    let scene = match ast.get("scene") {
        Some(entry) => scene::check(checker, entry).map(Some),
        None => Some(None),
    };
    let mut blocks = layout?;
    let (inputs, inputs_span) = inputs?;
    if let Some(demos_table) = ast.table("demos") {
        layout::apply_columns(checker, demos_table, &mut blocks);
        inputs::apply_clocks(checker, demos_table, &mut blocks, &inputs);
    }
    let (model, controller) = (model?, controller?);
    if !inputs::check_reproduction(checker, ast, &inputs, &model, &controller) {
        return None;
    }
    Some(Task {
        file: checker.file,
        path: path.to_path_buf(),
        name: name?,
        dt: dt?,
        derivatives: derivatives?,
        blocks,
        inputs,
        inputs_span,
        frames: frames?,
        demos: demos?,
        model,
        controller,
        scene: scene?,
    })
}
