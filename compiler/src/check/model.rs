//! The model section: K, tying, initialisation, EM limits, HSMM durations.

use taskc_lang::{Table, Value};

use taskc_runtime::caps;

use crate::check::Place;
use crate::check::values::{Checker, Dim};
use crate::task::{Acceleration, BasisUpdate, Init, Model, Temporal, Topology};

/// The largest covariance regulariser: a variance of 10^6 (a metre squared in millimetres)
/// is more than any coordinate of a demonstration spreads, so a larger one erases what the
/// data say, and far larger ones overflow the products of Gaussians.
pub const MAX_COV_REG: f64 = 1e6;
/// The range of `dt`: from a microsecond to an hour. Beyond, the controller's matrices
/// (powers of dt up to the fourth) leave the range where they can be factorised.
pub const DT_RANGE: (f64, f64) = (1e-6, 3600.0);

pub(crate) fn check(
    checker: &mut Checker<'_>,
    ast: &Table,
    root: Place<'_>,
    dt: Option<f64>,
) -> Option<Model> {
    let entry = checker.required(ast, "model", root, "model { k = 7 }")?;
    let Value::Table(table) = &entry.value.node else {
        return None;
    };
    let place = Place {
        span: entry.key.span,
        within: "`model`",
        recovered: table.recovered,
    };
    let k = checker
        .required(table, "k", place, "k = 7")
        .and_then(|entry| {
            Some((
                checker.count(entry, Dim::Plain, 1, caps::MAX_COMPONENTS as u64)? as usize,
                entry.value.span,
            ))
        });
    let mut ok = k.is_some();
    let table = Some(table);
    let alpha = checker.optional(table, "alpha", &mut ok, |c, e| {
        let range = taskc_runtime::plan::ALPHA_RANGE;
        c.scalar_in(e, Dim::Plain, *range.start(), *range.end())
    });
    let seed = checker.optional(table, "seed", &mut ok, |c, e| {
        c.count(e, Dim::Plain, 0, caps::MAX_SEED)
    });
    let cov_reg = checker.optional(table, "cov_reg", &mut ok, |c, e| {
        c.scalar_in(e, Dim::Plain, 0.0, MAX_COV_REG)
    });
    let spread = checker.optional(table, "spread", &mut ok, |c, e| {
        c.scalar_in(e, Dim::Plain, 0.0, taskc_runtime::caps::MAX_SPREAD)
    });
    let init = checker.optional(table, "init", &mut ok, |c, e| match c.name(e)? {
        "kbins" => Some(Init::KBins),
        _ => Some(Init::KMeans),
    });
    let topology = checker.optional(table, "topology", &mut ok, |c, e| match c.name(e)? {
        "ergodic" => Some(Topology::Ergodic),
        _ => Some(Topology::LeftRight),
    });
    let temporal = checker.optional(table, "temporal", &mut ok, |c, e| match c.name(e)? {
        "hmm" => Some(Temporal::Hmm),
        "none" => Some(Temporal::None),
        _ => Some(Temporal::Hsmm),
    });

    let em = table.and_then(|table| table.table("em"));
    let min_iter = checker.optional(em, "min_iter", &mut ok, |c, e| {
        c.count(e, Dim::Plain, 0, caps::MAX_ITERATIONS as u64)
    });
    let max_iter = checker.optional(em, "max_iter", &mut ok, |c, e| {
        c.count(e, Dim::Plain, 1, caps::MAX_ITERATIONS as u64)
    });
    if let (Some(min), Some(max), Some(entry)) =
        (min_iter, max_iter, em.and_then(|em| em.get("min_iter")))
        && min > max
    {
        ok &= checker.require(
            false,
            entry,
            min as f64,
            &format!("at most `max_iter` ({max})"),
            None,
        );
    }
    let tol = checker.optional(em, "tol", &mut ok, |c, e| c.positive(e, Dim::Plain));
    let acceleration = checker.optional(em, "acceleration", &mut ok, |c, e| match c.name(e)? {
        "squarem" => Some(Acceleration::Squarem),
        _ => Some(Acceleration::None),
    });

    let semi_tied = table.and_then(|table| table.table("semi_tied"));
    let b0 = checker.optional(semi_tied, "b0", &mut ok, |c, e| c.positive(e, Dim::Plain));
    let update = checker.optional(semi_tied, "update", &mut ok, |c, e| match c.name(e)? {
        "newton" => Some(BasisUpdate::Newton),
        _ => Some(BasisUpdate::Rows),
    });
    let sweeps = checker.optional(semi_tied, "sweeps", &mut ok, |c, e| {
        c.count(e, Dim::Plain, 1, 1000)
    });

    // Durations need the time step; when it is wrong, that is already reported.
    let dt = dt?;
    let hsmm = table.and_then(|table| table.table("hsmm"));
    let d_max = checker.optional(hsmm, "d_max", &mut ok, |c, e| {
        let steps = c.count(e, Dim::Duration { dt }, 1, caps::MAX_STEPS as u64)?;
        Some((steps as usize, e.value.span))
    });
    let duration_floor = checker.optional(hsmm, "duration_floor", &mut ok, |c, e| {
        c.scalar_in(e, Dim::Duration { dt }, 0.0, caps::MAX_STEPS as f64)
    });
    let duration_floor_span = hsmm
        .and_then(|hsmm| hsmm.get("duration_floor"))
        .map(|entry| entry.value.span);
    let (k, k_span) = k?;
    ok.then_some(Model {
        k,
        k_span,
        alpha,
        init,
        seed,
        cov_reg,
        spread,
        min_iter: min_iter.map(|v| v as usize),
        max_iter: max_iter.map(|v| v as usize),
        tol,
        acceleration,
        b0,
        update,
        sweeps: sweeps.map(|v| v as usize),
        topology,
        temporal,
        d_max,
        duration_floor,
        duration_floor_span,
    })
}
