//! The simulated arm as a client of `taskc serve`: at every step it reports the tool's
//! state, takes the reference the server answers with and tracks it for one step with its
//! differential inverse kinematics, so the motion is closed through the server rather than
//! planned once. A communication loss (no state for some steps, the arm holding its pose)
//! and an object moved mid-motion (the scene's frames sent anew) can be staged; the scene's
//! success check then judges what the arm did.
//!
//! The transport is the caller's: a function from a message to its reply, so the loop runs
//! over TCP (`taskc sim client`), a pipe, or a server in the same process.

use nalgebra::{DVector, Vector3};
use serde_json::{Map, Value, json};
use taskc_runtime::frames::FrameKind;
use taskc_runtime::layout::Layout;
use taskc_runtime::plan::Program;
use taskc_sim::arm::{Arm, Joints, Pose, TrackSettings};
use taskc_sim::execute::{Execution, TRACKING_STEP};
use taskc_sim::path;
use taskc_sim::report::Report;
use taskc_sim::scene::{Scene, tool_segments};

/// What to do to the loop.
#[derive(Clone, Debug, Default)]
pub struct Perturbation {
    /// From this step, send no state for this many steps; the arm holds its pose.
    pub loss: Option<(usize, usize)>,
    /// From this step on, the scene is this one (its frames are sent with the state).
    pub moved: Option<(usize, Scene)>,
}

/// The loop's outcome.
#[derive(Clone, Debug)]
pub struct ClosedLoop {
    /// The scene at the end: the moved one, if an object was moved.
    pub scene: Scene,
    pub execution: Execution,
    pub report: Report,
    /// The steps commanded, and those at which the server replanned, with its reason.
    pub commands: usize,
    pub replanned: Vec<(usize, String)>,
}

/// Runs the skill served behind `send` in `scene` with the arm at home.
pub fn closed_loop(
    program: &Program,
    scene: &Scene,
    arm: &Arm,
    perturbation: &Perturbation,
    send: &mut dyn FnMut(&Value) -> Result<Value, String>,
) -> Result<ClosedLoop, String> {
    let layout = &program.spec.layout;
    let dt = program.spec.dt;
    let mut joints = *scene.home();
    let mut pose = arm.forward(&joints);
    let mut state = tool_state(layout, &pose, &pose, dt)?;
    let started = send(&json!({
        "type": "start",
        "frames": frames_message(program, scene)?,
        "state": state.as_slice(),
    }))?;
    let mut horizon = expect(&started, "started")?["horizon"]
        .as_u64()
        .ok_or("the reply to start has no horizon")? as usize;
    let factor = (dt / TRACKING_STEP).ceil().max(1.0) as usize;
    let fine_dt = dt / factor as f64;
    let mut execution = Execution {
        dt: fine_dt,
        joints: vec![joints],
        poses: vec![pose],
        worst_position_error: 0.0,
        worst_angle_error: 0.0,
    };
    let mut now = scene.clone();
    let mut commands = 0;
    let mut replanned = Vec::new();
    let mut step = 0;
    while step + 1 < horizon {
        let lost = perturbation
            .loss
            .is_some_and(|(from, steps)| (from..from + steps).contains(&step));
        if lost {
            hold(&mut execution, &joints, &pose, factor);
            step += 1;
            continue;
        }
        let mut message = json!({"type": "state", "step": step, "state": state.as_slice()});
        if let Some((at, moved)) = &perturbation.moved
            && step == *at
        {
            now = moved.clone();
            message["frames"] = frames_message(program, &now)?;
        }
        let reply = send(&message)?;
        let command = expect(&reply, "command")?;
        commands += 1;
        if let Some(reason) = command["replanned"].as_str() {
            replanned.push((step, reason.to_string()));
        }
        if let Some(longer) = command["horizon"].as_u64() {
            horizon = longer as usize;
        }
        let target = reference_pose(layout, &command["reference"])?;
        let before = pose;
        (joints, pose) = track_one_step(
            arm,
            &mut execution,
            &joints,
            &pose,
            &target,
            factor,
            fine_dt,
        )?;
        state = tool_state(layout, &pose, &before, dt)?;
        step += 1;
    }
    send(&json!({"type": "stop"}))?;
    let report = now.check(&execution, arm);
    Ok(ClosedLoop {
        scene: now,
        execution,
        report,
        commands,
        replanned,
    })
}

/// The reply, if it is of `kind`; its error message otherwise.
fn expect<'a>(reply: &'a Value, kind: &str) -> Result<&'a Value, String> {
    if reply["type"] == kind {
        return Ok(reply);
    }
    Err(format!(
        "the server answered {} instead of `{kind}`: {}",
        reply["code"].as_str().unwrap_or("?"),
        reply["message"].as_str().unwrap_or(&reply.to_string())
    ))
}

/// The scene's frames as a message gives them: each of the task's frames by name, its pose
/// keyed like its columns.
fn frames_message(program: &Program, scene: &Scene) -> Result<Value, String> {
    let poses = scene.frames();
    if poses.len() != program.spec.frames.len() {
        return Err(format!(
            "the scene has {} frames and the task {}",
            poses.len(),
            program.spec.frames.len()
        ));
    }
    let mut frames = Map::new();
    for (frame, pose) in program.spec.frames.iter().zip(&poses) {
        if frame.kind != FrameKind::Pose {
            return Err(format!(
                "frame `{}` is not a pose; the scenes give poses",
                frame.name
            ));
        }
        let p = pose.pose.position;
        let q = pose.pose.orientation;
        frames.insert(
            frame.name.clone(),
            json!({"p.x": p.x, "p.y": p.y, "p.z": p.z, "q.w": q[0], "q.x": q[1], "q.y": q[2], "q.z": q[3]}),
        );
    }
    Ok(Value::Object(frames))
}

/// The tool's state in the task's layout: its pose, and its rates by the difference from
/// the pose one step before (the quaternion in the same hemisphere).
fn tool_state(
    layout: &Layout,
    pose: &Pose,
    before: &Pose,
    dt: f64,
) -> Result<DVector<f64>, String> {
    let (position, orientation) = tool_segments(layout).map_err(|error| error.to_string())?;
    let mut state = DVector::zeros(layout.dim());
    let q = pose.orientation;
    let sign = if (0..4).map(|i| q[i] * before.orientation[i]).sum::<f64>() < 0.0 {
        -1.0
    } else {
        1.0
    };
    for i in 0..3 {
        state[position.offset + i] = pose.position[i];
    }
    for i in 0..4 {
        state[orientation.offset + i] = q[i];
    }
    if let Some(rate) = layout.rate_offset(position) {
        for i in 0..3 {
            state[rate + i] = (pose.position[i] - before.position[i]) / dt;
        }
    }
    if let Some(rate) = layout.rate_offset(orientation) {
        for i in 0..4 {
            state[rate + i] = (q[i] - sign * before.orientation[i]) / dt;
        }
    }
    Ok(state)
}

/// The tool pose of a reply's reference.
fn reference_pose(layout: &Layout, reference: &Value) -> Result<Pose, String> {
    let values: Vec<f64> = reference
        .as_array()
        .ok_or("a command without a reference")?
        .iter()
        .map(|v| v.as_f64().ok_or("a reference value that is not a number"))
        .collect::<Result<_, _>>()?;
    if values.len() != layout.dim() {
        return Err(format!(
            "a reference of {} values for a layout of {}",
            values.len(),
            layout.dim()
        ));
    }
    let (position, orientation) = tool_segments(layout).map_err(|error| error.to_string())?;
    Ok(Pose {
        position: Vector3::new(
            values[position.offset],
            values[position.offset + 1],
            values[position.offset + 2],
        ),
        orientation: std::array::from_fn(|i| values[orientation.offset + i]),
    })
}

/// The arm tracks from `pose` to `target` over one step, in the fine steps
/// [`taskc_sim::execute::execute`] takes; the execution records them.
fn track_one_step(
    arm: &Arm,
    execution: &mut Execution,
    joints: &Joints,
    pose: &Pose,
    target: &Pose,
    factor: usize,
    fine_dt: f64,
) -> Result<(Joints, Pose), String> {
    let fine = path::resample(&[*pose, *target], factor + 1);
    let settings = TrackSettings {
        dt: fine_dt,
        ..TrackSettings::default()
    };
    let tracking = arm
        .track(&fine[1..], joints, &settings)
        .map_err(|error| format!("the arm cannot follow the reference: {error}"))?;
    let worst = |errors: &[f64]| errors.iter().copied().fold(0.0, f64::max);
    execution.worst_position_error = execution
        .worst_position_error
        .max(worst(&tracking.position_errors));
    execution.worst_angle_error = execution
        .worst_angle_error
        .max(worst(&tracking.angle_errors));
    execution.joints.extend(&tracking.joints);
    execution.poses.extend(&tracking.poses);
    let last = *tracking.joints.last().ok_or("the arm tracked nothing")?;
    Ok((last, arm.forward(&last)))
}

/// One step of the arm holding still.
fn hold(execution: &mut Execution, joints: &Joints, pose: &Pose, factor: usize) {
    for _ in 0..factor {
        execution.joints.push(*joints);
        execution.poses.push(*pose);
    }
}
