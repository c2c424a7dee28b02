//! The task's simulator scene, with the simulator's defaults where the file is silent.

use taskc_runtime::plan::ScenePlan;
use taskc_sim::scene::{Kind, defaults};

use crate::task::{Scene, SceneKind};

/// The scene of the program; `None` without one.
pub fn lower(scene: Option<&Scene>) -> Option<ScenePlan> {
    let scene = scene?;
    let given = |value: Option<[f64; 3]>, default: [f64; 3]| value.unwrap_or(default);
    let seed = scene.seed.unwrap_or(0);
    match (&scene.kind, defaults(kind(&scene.kind))) {
        (
            SceneKind::Valve(valve),
            ScenePlan::Valve {
                center,
                axis,
                radius,
                initial_angle,
                goal_angle,
                ..
            },
        ) => Some(ScenePlan::Valve {
            center: given(valve.center, center),
            axis: given(valve.axis, axis),
            radius: valve.radius.unwrap_or(radius),
            initial_angle: valve.initial_angle.unwrap_or(initial_angle),
            goal_angle: valve.goal_angle.unwrap_or(goal_angle),
            seed,
        }),
        (
            SceneKind::PickPlace(file),
            ScenePlan::PickPlace {
                object,
                object_yaw,
                obstacle,
                obstacle_size,
                target,
                ..
            },
        ) => Some(ScenePlan::PickPlace {
            object: given(file.object, object),
            object_yaw: file.object_yaw.unwrap_or(object_yaw),
            obstacle: given(file.obstacle, obstacle),
            obstacle_size: given(file.obstacle_size, obstacle_size),
            target: given(file.target, target),
            seed,
        }),
        _ => unreachable!("the simulator's defaults are of the kind asked for"),
    }
}

fn kind(scene: &SceneKind) -> Kind {
    match scene {
        SceneKind::Valve(_) => Kind::Valve,
        SceneKind::PickPlace(_) => Kind::PickPlace,
    }
}
