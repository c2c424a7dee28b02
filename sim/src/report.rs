//! A success report: each criterion of a scene's check with its measured value and limit.

use std::fmt;

/// One criterion: passed or not, what was measured, and the limit it was held to; its JSON
/// form is a criterion of `taskc run --sim --format json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Criterion {
    pub name: &'static str,
    pub passed: bool,
    pub value: f64,
    /// `value` must be at most this (or at least, with `at_least`).
    pub limit: f64,
    pub at_least: bool,
    pub unit: &'static str,
}

impl Criterion {
    /// Passed when `value <= limit`.
    pub fn at_most(name: &'static str, value: f64, limit: f64, unit: &'static str) -> Criterion {
        Criterion {
            name,
            passed: value <= limit,
            value,
            limit,
            at_least: false,
            unit,
        }
    }

    /// Passed when `value >= limit` and the precondition `held`.
    pub fn at_least(
        name: &'static str,
        held: bool,
        value: f64,
        limit: f64,
        unit: &'static str,
    ) -> Criterion {
        Criterion {
            name,
            passed: held && value >= limit,
            value,
            limit,
            at_least: true,
            unit,
        }
    }

    /// Passed when `value <= limit` and the precondition `held`.
    pub fn within(
        name: &'static str,
        held: bool,
        value: f64,
        limit: f64,
        unit: &'static str,
    ) -> Criterion {
        Criterion {
            passed: held && value <= limit,
            ..Criterion::at_most(name, value, limit, unit)
        }
    }
}

/// Every criterion of a check; the motion succeeded when all passed.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    pub criteria: Vec<Criterion>,
}

impl Report {
    pub fn success(&self) -> bool {
        self.criteria.iter().all(|c| c.passed)
    }

    /// The names of the criteria that failed, in order.
    pub fn failed(&self) -> Vec<&'static str> {
        self.criteria
            .iter()
            .filter(|c| !c.passed)
            .map(|c| c.name)
            .collect()
    }

    /// The criterion of this name, if the check has one.
    pub fn criterion(&self, name: &str) -> Option<&Criterion> {
        self.criteria.iter().find(|c| c.name == name)
    }

    /// The report of a run of `steps` steps in the scene `scene` (its description), in the
    /// form `taskc run --sim --format json` prints.
    pub fn summary(&self, scene: String, steps: usize) -> Summary<'_> {
        Summary {
            scene,
            steps,
            success: self.success(),
            criteria: &self.criteria,
        }
    }
}

/// A run in a scene as its JSON report has it: the scene, the steps, success, every
/// criterion.
#[derive(Debug, serde::Serialize)]
pub struct Summary<'a> {
    pub scene: String,
    pub steps: usize,
    pub success: bool,
    pub criteria: &'a [Criterion],
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for c in &self.criteria {
            let verdict = if c.passed { "ok  " } else { "FAIL" };
            let relation = if c.at_least { ">=" } else { "<=" };
            writeln!(
                f,
                "{verdict} {:<9} {:.4} {} (needs {relation} {:.4})",
                c.name, c.value, c.unit, c.limit
            )?;
        }
        let verdict = if self.success() { "success" } else { "failure" };
        write!(f, "{verdict}")
    }
}
