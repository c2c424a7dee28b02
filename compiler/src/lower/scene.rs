//! The task's simulator scene, with the bundled scene's defaults where the file is silent.

use taskc_runtime::plan::ScenePlan;
use taskc_runtime::sim::pick_place::PickPlaceScene;
use taskc_runtime::sim::valve::Valve;

use crate::task::{Scene, SceneKind};

/// The scene of the program; `None` without one.
pub fn lower(scene: Option<&Scene>) -> Option<ScenePlan> {
    let scene = scene?;
    match &scene.kind {
        SceneKind::Valve(valve) => {
            let defaults = Valve::baxter();
            Some(ScenePlan::Valve {
                center: valve.center.unwrap_or(defaults.centre.into()),
                axis: valve.axis.unwrap_or(defaults.axis.into()),
                radius: valve.radius.unwrap_or(defaults.radius),
                initial_angle: valve.initial_angle.unwrap_or(std::f64::consts::FRAC_PI_2),
                goal_angle: valve.goal_angle.unwrap_or(0.0),
                seed: scene.seed.unwrap_or(0),
            })
        }
        SceneKind::PickPlace(scene_file) => {
            let defaults = PickPlaceScene::new();
            Some(ScenePlan::PickPlace {
                object: scene_file.object.unwrap_or(defaults.object.into()),
                object_yaw: scene_file.object_yaw.unwrap_or(defaults.object_yaw),
                obstacle: scene_file.obstacle.unwrap_or(defaults.obstacle.into()),
                obstacle_size: scene_file
                    .obstacle_size
                    .unwrap_or(defaults.obstacle_size.into()),
                target: scene_file.target.unwrap_or(defaults.target.into()),
                seed: scene.seed.unwrap_or(0),
            })
        }
    }
}
