//! The optional simulator scene.

use taskc_lang::{Entry, Table, Value};

use crate::check::values::{Checker, Dim};
use crate::errors::SemanticError;
use crate::task::{PickPlaceScene, Scene, SceneKind, ValveScene};
use crate::units::Kind;

pub(crate) fn check(checker: &mut Checker<'_>, entry: &Entry) -> Option<Scene> {
    let Value::Table(table) = &entry.value.node else {
        return None;
    };
    let mut ok = true;
    let seed = checker.optional(Some(table), "seed", &mut ok, |c, e| {
        c.count(e, Dim::Plain, 0, taskc_runtime::caps::MAX_SEED)
    });
    let kind = match (table.get("valve"), table.get("pick_place")) {
        (Some(valve), Some(pick_place)) => {
            checker.report(SemanticError::Conflict {
                first: valve.key.span,
                second: pick_place.key.span,
                first_key: "valve".to_string(),
                second_key: "pick_place".to_string(),
            });
            return None;
        }
        (Some(valve), None) => {
            SceneKind::Valve(valve_scene(checker, valve.value.node.as_table()?, &mut ok))
        }
        (None, Some(scene)) => SceneKind::PickPlace(pick_place_scene(
            checker,
            scene.value.node.as_table()?,
            &mut ok,
        )),
        (None, None) => {
            checker.report(SemanticError::Missing {
                span: entry.key.span,
                what: "a scene kind".to_string(),
                within: "`scene`".to_string(),
                example: "scene { valve { initial_angle = 90 deg } }",
            });
            return None;
        }
    };
    ok.then_some(Scene { seed, kind })
}

fn valve_scene(checker: &mut Checker<'_>, table: &Table, ok: &mut bool) -> ValveScene {
    let table = Some(table);
    ValveScene {
        center: checker.optional(table, "center", ok, |c, e| {
            c.vector::<3>(e, Dim::Of(Kind::Length))
        }),
        axis: checker.optional(table, "axis", ok, |c, e| {
            let axis = c.vector::<3>(e, Dim::Plain)?;
            let norm = axis.iter().map(|v| v * v).sum::<f64>().sqrt();
            c.require(norm > 0.0, e, norm, "a non-zero direction", None)
                .then_some(axis)
        }),
        radius: checker.optional(table, "radius", ok, |c, e| {
            c.positive(e, Dim::Of(Kind::Length))
        }),
        initial_angle: checker.optional(table, "initial_angle", ok, |c, e| {
            c.scalar(e, Dim::Of(Kind::Angle))
        }),
        goal_angle: checker.optional(table, "goal_angle", ok, |c, e| {
            c.scalar(e, Dim::Of(Kind::Angle))
        }),
    }
}

fn pick_place_scene(checker: &mut Checker<'_>, table: &Table, ok: &mut bool) -> PickPlaceScene {
    let table = Some(table);
    let position = |c: &mut Checker<'_>, e: &Entry| c.vector::<3>(e, Dim::Of(Kind::Length));
    PickPlaceScene {
        object: checker.optional(table, "object", ok, position),
        object_yaw: checker.optional(table, "object_yaw", ok, |c, e| {
            c.scalar(e, Dim::Of(Kind::Angle))
        }),
        obstacle: checker.optional(table, "obstacle", ok, position),
        obstacle_size: checker.optional(table, "obstacle_size", ok, |c, e| {
            let size = c.vector::<3>(e, Dim::Of(Kind::Length))?;
            let smallest = size.iter().copied().fold(f64::INFINITY, f64::min);
            c.require(
                smallest > 0.0,
                e,
                smallest,
                "above 0 in every direction",
                None,
            )
            .then_some(size)
        }),
        target: checker.optional(table, "target", ok, position),
    }
}
