//! `taskc serve`: the closed loop through `--stdio` is `taskc run` of the same situation, a
//! takeover after N observed steps is `run --takeover N`, frames that move and states that
//! stop coming replan, and every message at fault is answered while the episode goes on.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

use common::{succeed, text};
use serde_json::{Value, json};
use taskc_runtime::data::CsvTable;
use taskc_serve::client::Client;

/// A trained valve model in a fresh folder.
fn valve_model() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("valve.model.json");
    succeed(&["train", "tasks/valve.task", "-o", model.to_str().unwrap()]);
    (dir, model)
}

struct Served {
    child: Child,
    client: Client<ChildStdout, ChildStdin>,
}

impl Served {
    fn stdio(task: &str, model: &Path) -> Served {
        let mut child = Command::new(env!("CARGO_BIN_EXE_taskc"))
            .args(["serve", task, "--model", model.to_str().unwrap(), "--stdio"])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("taskc serve runs");
        let client = Client::new(child.stdout.take().unwrap(), child.stdin.take().unwrap());
        Served { child, client }
    }

    fn send(&mut self, message: Value) -> Value {
        self.client.send(&message).expect("a reply")
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The rows of a trajectory file, as numbers.
fn rows(csv: &str) -> Vec<Vec<f64>> {
    CsvTable::parse(Path::new("trajectory"), csv).unwrap().rows
}

/// The state columns of a trajectory row (after `t`, before `state`).
fn state_of(row: &[f64]) -> Vec<f64> {
    row[1..row.len() - 1].to_vec()
}

/// The frames of a valve demonstration's first row, as a `start` message gives them.
fn valve_frames(demo: usize) -> Value {
    let path = format!("data/baxter_valve/demo_{demo}.csv");
    let table = CsvTable::read(Path::new(&path)).unwrap();
    let mut frames = serde_json::Map::new();
    for frame in ["valve_start", "valve_goal"] {
        let mut values = serde_json::Map::new();
        for (name, value) in table.header.iter().zip(&table.rows[0]) {
            if let Some(key) = name.strip_prefix(&format!("{frame}.")) {
                values.insert(key.to_string(), json!(value));
            }
        }
        frames.insert(frame.to_string(), Value::Object(values));
    }
    Value::Object(frames)
}

fn numbers(value: &Value) -> Vec<f64> {
    value
        .as_array()
        .expect("an array")
        .iter()
        .map(|v| v.as_f64().expect("a number"))
        .collect()
}

/// The double integrator the client's robot is: `x += dt v + dt^2 u / 2`, `v += dt u`.
fn integrate(state: &[f64], command: &[f64], dt: f64) -> Vec<f64> {
    let n = command.len();
    let mut next = state.to_vec();
    for i in 0..n {
        next[i] += dt * state[n + i] + 0.5 * dt * dt * command[i];
        next[n + i] += dt * command[i];
    }
    next
}

/// The valve's quaternion (values 4-7) at unit norm with its rate scaled alike, as `taskc
/// run` writes its states.
fn renormalised(state: &[f64]) -> Vec<f64> {
    let mut state = state.to_vec();
    let norm = state[3..7].iter().map(|q| q * q).sum::<f64>().sqrt();
    for i in 3..7 {
        state[i] /= norm;
        state[7 + i] /= norm;
    }
    state
}

fn largest_difference(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Drives the served skill from `step` with the commands it sends, as a robot that executes
/// them exactly; returns the states reached, renormalised as `run` writes them.
fn drive(served: &mut Served, mut state: Vec<f64>, from: usize, horizon: usize) -> Vec<Vec<f64>> {
    let mut reached = Vec::new();
    for step in from..horizon - 1 {
        let reply = served.send(json!({"type": "state", "step": step, "state": state}));
        assert_eq!(reply["type"], "command", "step {step}: {reply}");
        assert_eq!(reply["step"], step);
        let command = numbers(&reply["command"]);
        state = integrate(&state, &command, 0.1);
        let reference = numbers(&reply["reference"]);
        assert!(
            largest_difference(&renormalised(&state), &reference) < 1e-12,
            "the reference is the state the command leads to"
        );
        reached.push(renormalised(&state));
    }
    reached
}

#[test]
fn the_closed_loop_through_stdio_is_taskc_run() {
    let (dir, model) = valve_model();
    let trajectory = dir.path().join("run.csv");
    let model_arg = model.to_str().unwrap();
    succeed(&[
        "run",
        "tasks/valve.task",
        "--model",
        model_arg,
        "--demo",
        "5",
        "-o",
        trajectory.to_str().unwrap(),
    ]);
    let run = rows(&std::fs::read_to_string(&trajectory).unwrap());
    let horizon = run.len();
    let mut served = Served::stdio("tasks/valve.task", &model);
    let start = state_of(&run[0]);
    let started = served.send(json!({
        "type": "start", "frames": valve_frames(5), "state": start, "horizon": horizon
    }));
    assert_eq!(started["type"], "started", "{started}");
    assert_eq!(started["protocol"], 1);
    assert_eq!(started["horizon"], horizon);
    assert_eq!(started["feedback"], true);
    let reached = drive(&mut served, start, 0, horizon);
    for (t, state) in reached.iter().enumerate() {
        let difference = largest_difference(state, &state_of(&run[t + 1]));
        assert!(difference < 1e-9, "step {}: {difference}", t + 1);
    }
    assert_eq!(served.send(json!({"type": "stop"}))["steps"], horizon - 1);
}

#[test]
fn a_takeover_after_n_observed_steps_is_run_takeover_n() {
    let (dir, model) = valve_model();
    let trajectory = dir.path().join("takeover.csv");
    let model_arg = model.to_str().unwrap();
    let n = 40;
    succeed(&[
        "run",
        "tasks/valve.task",
        "--model",
        model_arg,
        "--demo",
        "6",
        "--takeover",
        "40",
        "-o",
        trajectory.to_str().unwrap(),
    ]);
    let run = rows(&std::fs::read_to_string(&trajectory).unwrap());
    let horizon = run.len();
    let mut served = Served::stdio("tasks/valve.task", &model);
    let started = served.send(json!({
        "type": "start", "frames": valve_frames(6), "state": state_of(&run[0]), "horizon": horizon
    }));
    assert_eq!(started["type"], "started", "{started}");
    for (step, row) in run.iter().enumerate().take(n).skip(1) {
        let observed = served.send(json!({"type": "observe", "state": state_of(row)}));
        assert_eq!(observed["type"], "observed", "{observed}");
        assert_eq!(observed["step"], step);
        let h = numbers(&observed["h"]);
        assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    }
    // While the operator drives, the robot is not commanded.
    let refused =
        served.send(json!({"type": "state", "step": n - 1, "state": state_of(&run[n - 1])}));
    assert_eq!(refused["code"], "E0705", "{refused}");
    let planned = served.send(json!({"type": "takeover"}));
    assert_eq!(planned["type"], "planned", "{planned}");
    assert_eq!(planned["step"], n - 1);
    let reached = drive(&mut served, state_of(&run[n - 1]), n - 1, horizon);
    for (i, state) in reached.iter().enumerate() {
        let t = n + i;
        let difference = largest_difference(state, &state_of(&run[t]));
        assert!(difference < 1e-9, "step {t}: {difference}");
        // The trajectory's `state` column is the plan's, 1-based as the replies'.
        let _ = t;
    }
}

/// Messages at fault, each answered with its code; the episode goes on after every one.
#[test]
fn every_fault_is_answered_and_the_episode_goes_on() {
    let (_dir, model) = valve_model();
    let mut served = Served::stdio("tasks/valve.task", &model);
    let before = served
        .client
        .send_line(r#"{"type": "state", "step": 0, "state": []}"#)
        .unwrap()
        .to_string();
    assert!(before.contains("E0704"), "{before}");
    let start: Vec<f64> = vec![
        0.37, -0.73, 0.25, 0.186, 0.0, -0.713, 0.676, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    ];
    let started = served.send(json!({"type": "start", "frames": valve_frames(5), "state": start}));
    assert_eq!(started["type"], "started", "{started}");
    let mut state = start.clone();
    let mut step = 0;
    let faults: Vec<(String, &str)> = vec![
        (r#"{"type": "state", "step": 1, "sta"#.to_string(), "E0701"),
        ("not json at all".to_string(), "E0701"),
        (String::new(), "E0701"),
        (r#"{"type": "state", "step": 1, "state": [NaN]}"#.to_string(), "E0701"),
        (r#"{"type": "jump"}"#.to_string(), "E0702"),
        (r#"{"step": 1}"#.to_string(), "E0702"),
        (r#"{"type": "state", "state": [1]}"#.to_string(), "E0703"),
        (json!({"type": "state", "step": "STEP", "state": [1.0, 2.0]}).to_string(), "E0402"),
        (json!({"type": "state", "step": "STEP", "state": vec![1.0; 15]}).to_string(), "E0402"),
        (json!({"type": "state", "step": "STEP", "state": {"x": 1}}).to_string(), "E0703"),
        (json!({"type": "state", "step": 10_000, "state": start}).to_string(), "E0419"),
        (json!({"type": "state", "step": "STEP", "state": start, "frames": {"valve": {}}}).to_string(), "E0706"),
        (json!({"type": "state", "step": "STEP", "state": start, "frames": {"valve_goal": {"p.x": 1}}}).to_string(), "E0706"),
        (format!("{{\"type\": \"stop\", \"pad\": \"{}\"}}", "x".repeat(70_000)), "E0707"),
    ];
    for (line, code) in &faults {
        let line = &line.replace("\"STEP\"", &step.to_string());
        let reply: Value = serde_json::from_str(served.client.send_line(line).unwrap()).unwrap();
        assert_eq!(reply["type"], "error", "{line:.80}: {reply}");
        assert_eq!(reply["code"], *code, "{line:.80}: {reply}");
        assert!(!reply["message"].as_str().unwrap().is_empty());
        // The next valid message is served.
        let reply = served.send(json!({"type": "state", "step": step, "state": state}));
        assert_eq!(reply["type"], "command", "after {line:.80}: {reply}");
        state = numbers(&reply["reference"]);
        step += 1;
        // A step already commanded is out of order.
        let again = served.send(json!({"type": "state", "step": step - 1, "state": state}));
        assert_eq!(again["code"], "E0705", "{again}");
    }
    // A non-finite value cannot be written in JSON; a value too large to be a double is
    // refused as JSON too.
    let huge = served
        .client
        .send_line(&format!(
            r#"{{"type":"state","step":{step},"state":[1e999]}}"#
        ))
        .unwrap()
        .to_string();
    assert!(huge.contains("E0701"), "{huge}");
    let output = served.child.stderr.take();
    drop(output);
}

#[test]
fn serve_refuses_an_open_address_without_a_token_and_a_missing_model() {
    let (_dir, model) = valve_model();
    let output = common::taskc(&[
        "serve",
        "tasks/valve.task",
        "--model",
        model.to_str().unwrap(),
        "--listen",
        "0.0.0.0:0",
    ]);
    assert_eq!(output.status.code(), Some(1));
    assert!(
        text(&output.stderr).contains("--token-file"),
        "{}",
        text(&output.stderr)
    );
    let output = common::taskc(&[
        "serve",
        "tasks/valve.task",
        "--model",
        "no/such.model.json",
        "--stdio",
    ]);
    assert_eq!(output.status.code(), Some(1));
    assert!(text(&output.stderr).contains("no/such.model.json"));
    let output = common::taskc(&[
        "serve",
        "tasks/valve.task",
        "--model",
        model.to_str().unwrap(),
    ]);
    assert_eq!(
        output.status.code(),
        Some(2),
        "clap: --stdio or --listen is required"
    );
}

mod in_process {
    //! The protocol without a process: frames that move, states that stop coming, and ten
    //! thousand malformed lines.

    use std::io::Cursor;
    use std::path::Path;

    use nalgebra::DVector;
    use rand::{Rng, RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use serde_json::{Value, json};
    use taskc_compiler::{FsLoader, compile_path};
    use taskc_runtime::frames::FramePoses;
    use taskc_runtime::skill::{self, Situation};
    use taskc_serve::transport::{Line, read_line, reply_to};
    use taskc_serve::{Service, Session};

    use super::{numbers, valve_frames};

    fn service() -> Service {
        let lowered = compile_path(Path::new("tasks/valve.task"), &FsLoader)
            .expect("bundled task")
            .lowered
            .expect("the task lowers");
        let model = skill::train(&lowered.plan, &lowered.demonstrations, None)
            .expect("training runs")
            .model;
        Service::new(
            lowered.program,
            model,
            Box::new(|horizon| match horizon {
                2..=1000 => Ok(()),
                _ => Err(format!("{horizon} steps is out of range")),
            }),
        )
    }

    fn send(session: &mut Session, message: Value) -> Value {
        serde_json::to_value(session.handle(&message.to_string())).unwrap()
    }

    fn start_state() -> Vec<f64> {
        let table =
            taskc_runtime::data::CsvTable::read(Path::new("data/baxter_valve/demo_5.csv")).unwrap();
        let names = [
            "x", "y", "z", "qw", "qx", "qy", "qz", "dx", "dy", "dz", "dqw", "dqx", "dqy", "dqz",
        ];
        names
            .iter()
            .map(|name| table.rows[0][table.header.iter().position(|h| h == name).unwrap()])
            .collect()
    }

    /// Runs the episode to `until`, each state the reference of the step before.
    fn run_to(
        session: &mut Session,
        mut state: Vec<f64>,
        from: usize,
        until: usize,
    ) -> (Vec<Vec<f64>>, Vec<f64>) {
        let mut motion = Vec::new();
        for step in from..until {
            motion.push(state.clone());
            let reply = send(
                session,
                json!({"type": "state", "step": step, "state": state}),
            );
            assert_eq!(reply["type"], "command", "{reply}");
            state = numbers(&reply["reference"]);
        }
        (motion, state)
    }

    /// Opens an episode in demo 5's situation: its frames and the planned horizon.
    fn open(session: &mut Session) -> (Value, usize) {
        let frames = valve_frames(5);
        let started = send(
            session,
            json!({"type": "start", "frames": frames, "state": start_state()}),
        );
        let horizon = started["horizon"].as_u64().unwrap() as usize;
        (frames, horizon)
    }

    /// The control a fresh `reproduce` gives at `step` for `motion`, whose last state is the
    /// current one, with the frames of each step from `frames_at`.
    fn fresh_control(
        service: &Service,
        horizon: usize,
        frames_at: impl Fn(usize) -> Vec<taskc_runtime::frames::Frame>,
        motion: &[Vec<f64>],
        step: usize,
    ) -> Vec<f64> {
        let poses: Vec<_> = (0..horizon).map(frames_at).collect();
        let situation = Situation {
            frames: (0..poses[0].len())
                .map(|i| FramePoses::Varying(poses.iter().map(|at| at[i].clone()).collect()))
                .collect(),
            observed: motion
                .iter()
                .map(|s| DVector::from_vec(s.clone()))
                .collect(),
        };
        let fresh =
            skill::reproduce(&service.program, &service.model, &situation, horizon).unwrap();
        let current = DVector::from_vec(motion.last().unwrap().clone());
        let command = fresh.command(&service.program, step, &current).unwrap();
        command.control.unwrap().iter().copied().collect()
    }

    /// A frame that moves at step 30 replans from there: the command is that of a fresh
    /// reproduction of the motion so far, with the frame's old pose before step 30 and its
    /// new one from then on.
    #[test]
    fn a_moved_frame_replans_from_the_current_step() {
        let service = service();
        let mut session = Session::new(&service);
        let (frames, horizon) = open(&mut session);
        let (mut motion, state) = run_to(&mut session, start_state(), 0, 30);
        // The same frames again change nothing.
        let same = send(
            &mut session,
            json!({"type": "state", "step": 30, "state": state, "frames": {"valve_goal": frames["valve_goal"]}}),
        );
        assert!(same.get("replanned").is_none(), "{same}");
        motion.push(state);
        let state = numbers(&same["reference"]);
        let mut goal = frames["valve_goal"].clone();
        goal["p.x"] = json!(goal["p.x"].as_f64().unwrap() + 0.05);
        let moved = send(
            &mut session,
            json!({"type": "state", "step": 31, "state": state, "frames": {"valve_goal": goal}}),
        );
        assert_eq!(moved["replanned"], "frames", "{moved}");
        motion.push(state);

        let old = super::frames_of(&service, &frames);
        let mut new_frames = frames.clone();
        new_frames["valve_goal"] = goal;
        let new = super::frames_of(&service, &new_frames);
        let frames_at = |t: usize| if t < 31 { old.clone() } else { new.clone() };
        let expected = fresh_control(&service, horizon, frames_at, &motion, 31);
        let difference = super::largest_difference(&numbers(&moved["command"]), &expected);
        assert!(difference < 1e-12, "{difference}");
        assert_ne!(numbers(&same["command"]).len(), 0);
    }

    /// A frame moved at step 31, moved on at 32 and back at 36 gives, at each of those
    /// steps, the command of a fresh reproduction with its poses piece by piece (steps where
    /// the forward variable still weighs two states, so that the first poses matter).
    #[test]
    fn a_frame_moved_again_and_back_replans_with_every_pose_it_held() {
        let service = service();
        let mut session = Session::new(&service);
        let (frames, horizon) = open(&mut session);
        let (mut motion, mut state) = run_to(&mut session, start_state(), 0, 31);
        let goal_at = |dx: f64| {
            let mut goal = frames["valve_goal"].clone();
            goal["p.x"] = json!(goal["p.x"].as_f64().unwrap() + dx);
            goal
        };
        // (step, the goal's offset from then on)
        let moves = [(31, 0.05), (32, -0.03), (36, 0.0)];
        // The goal's offset at step t as known at step `now`.
        let offset_at = |t: usize, now: usize| {
            moves
                .iter()
                .rev()
                .find(|(from, _)| *from <= t.min(now))
                .map_or(0.0, |(_, dx)| *dx)
        };
        // The frames for each offset the goal takes, read once.
        let poses: Vec<(f64, Vec<_>)> = [0.0, 0.05, -0.03]
            .into_iter()
            .map(|dx| {
                let mut moved = frames.clone();
                moved["valve_goal"] = goal_at(dx);
                (dx, super::frames_of(&service, &moved))
            })
            .collect();
        let poses_of = |dx: f64| {
            let (_, poses) = poses.iter().find(|(offset, _)| *offset == dx).unwrap();
            poses.clone()
        };
        for step in 31..37 {
            let mut message = json!({"type": "state", "step": step, "state": state});
            let moved = moves.iter().any(|(from, _)| *from == step);
            if moved {
                message["frames"] = json!({"valve_goal": goal_at(offset_at(step, step))});
            }
            let reply = send(&mut session, message);
            assert_eq!(reply["type"], "command", "{reply}");
            motion.push(state.clone());
            if moved {
                assert_eq!(reply["replanned"], "frames", "{reply}");
                let frames_at = |t: usize| poses_of(offset_at(t, step));
                let expected = fresh_control(&service, horizon, frames_at, &motion, step);
                let difference = super::largest_difference(&numbers(&reply["command"]), &expected);
                assert!(difference < 1e-12, "step {step}: {difference}");
            }
            state = numbers(&reply["reference"]);
        }
    }

    /// After ten steps without a state, the motion is planned again from the state the
    /// robot is in, and the horizon grows by the ten steps missed.
    #[test]
    fn a_communication_loss_replans_and_keeps_the_time_left() {
        let service = service();
        let mut session = Session::new(&service);
        let started = send(
            &mut session,
            json!({"type": "start", "frames": valve_frames(5), "state": start_state()}),
        );
        let horizon = started["horizon"].as_u64().unwrap() as usize;
        let (_, state) = run_to(&mut session, start_state(), 0, 20);
        let resumed = send(
            &mut session,
            json!({"type": "state", "step": 30, "state": state}),
        );
        assert_eq!(resumed["replanned"], "resumed", "{resumed}");
        assert_eq!(resumed["horizon"], horizon + 10);
        let state = numbers(&resumed["reference"]);
        let (_, _) = run_to(&mut session, state, 31, horizon + 9);
        let end = send(
            &mut session,
            json!({"type": "state", "step": horizon + 9, "state": start_state()}),
        );
        assert_eq!(end["code"], "E0419", "{end}");
    }

    /// Ten thousand lines made by breaking valid messages (cut, bytes changed, deleted or
    /// repeated, values swapped for others): every line is answered with one reply, and the
    /// next valid message is served.
    #[test]
    fn ten_thousand_malformed_lines_are_each_answered() {
        let service = service();
        let mut session = Session::new(&service);
        let start = json!({"type": "start", "frames": valve_frames(5), "state": start_state()});
        let valid = [
            start.to_string(),
            json!({"type": "state", "step": 3, "state": start_state()}).to_string(),
            json!({"type": "state", "step": 5, "state": start_state(), "frames": valve_frames(6)})
                .to_string(),
            json!({"type": "observe", "state": start_state()}).to_string(),
            r#"{"type": "takeover"}"#.to_string(),
            r#"{"type": "stop"}"#.to_string(),
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let state = start_state();
        let mut next = resync(&mut session, &start);
        let mut errors = 0;
        for _ in 0..10_000 {
            let mut bytes = valid[rng.random_range(0..valid.len())].as_bytes().to_vec();
            break_line(&mut rng, &mut bytes);
            if bytes.is_empty() {
                bytes.push(b' ');
            }
            let mut reader = Cursor::new(bytes);
            let mut replies = 0;
            while let Some(line) =
                read_line(&mut reader, taskc_serve::protocol::MAX_MESSAGE_BYTES).unwrap()
            {
                let reply = serde_json::to_value(reply_to(&mut session, line)).unwrap();
                assert!(reply["type"].is_string(), "{reply}");
                errors += usize::from(reply["type"] == "error");
                replies += 1;
            }
            assert!(replies >= 1);
            let reply = send(
                &mut session,
                json!({"type": "state", "step": next, "state": state}),
            );
            next = match reply["type"].as_str() {
                Some("command") if next + 3 < 200 => next + 1,
                _ => resync(&mut session, &start),
            };
        }
        assert!(errors > 9_000, "most broken lines are errors: {errors}");
        let _ = Line::TooLong;
    }

    /// A fresh episode; the next step to command.
    fn resync(session: &mut Session, start: &Value) -> usize {
        let started = send(session, start.clone());
        assert_eq!(started["type"], "started", "{started}");
        0
    }

    fn break_line(rng: &mut ChaCha8Rng, bytes: &mut Vec<u8>) {
        let noise: &[&[u8]] = &[
            b"null", b"-1", b"1e999", b"\"x\"", b"[]", b"{}", b"NaN", b",", b"\xff", b"\n",
            b"1e308",
        ];
        for _ in 0..rng.random_range(1..4) {
            let at = rng.random_range(0..=bytes.len());
            match rng.random_range(0..5) {
                0 => bytes.truncate(at),
                1 if at < bytes.len() => bytes[at] = rng.random(),
                2 if at < bytes.len() => {
                    bytes.remove(at);
                }
                3 => {
                    let piece = noise[rng.random_range(0..noise.len())];
                    bytes.splice(at..at, piece.iter().copied());
                }
                _ => {
                    let end = (at + rng.random_range(1..20)).min(bytes.len());
                    let piece = bytes[at..end].to_vec();
                    bytes.splice(at..at, piece);
                }
            }
        }
        let _ = rng.next_u32();
    }
}

/// The frames of a message as the server reads them.
fn frames_of(service: &taskc_serve::Service, frames: &Value) -> Vec<taskc_runtime::frames::Frame> {
    let table = CsvTable {
        path: PathBuf::from("frames"),
        header: frames
            .as_object()
            .unwrap()
            .iter()
            .flat_map(|(name, values)| {
                values
                    .as_object()
                    .unwrap()
                    .keys()
                    .map(move |key| format!("{name}.{key}"))
            })
            .collect(),
        rows: vec![
            frames
                .as_object()
                .unwrap()
                .values()
                .flat_map(|values| {
                    values
                        .as_object()
                        .unwrap()
                        .values()
                        .map(|v| v.as_f64().unwrap())
                })
                .collect(),
        ],
    };
    taskc_runtime::data::frames_of(&table, &service.program.spec)
        .unwrap()
        .iter()
        .map(|poses| poses.at(0).clone())
        .collect()
}

mod tcp {
    //! The TCP server: a token for every episode, a bound on the clients, and a client that
    //! vanishes frees its place.

    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};

    use serde_json::json;
    use taskc_serve::client::connect;

    use super::{Served, valve_frames, valve_model};

    /// `taskc serve --listen 127.0.0.1:0` with `extra` arguments; the address it listens on.
    fn listen(model: &std::path::Path, extra: &[&str]) -> (Served, String) {
        let mut args = vec![
            "serve",
            "tasks/valve.task",
            "--model",
            model.to_str().unwrap(),
            "--listen",
            "127.0.0.1:0",
        ];
        args.extend_from_slice(extra);
        let mut child = Command::new(env!("CARGO_BIN_EXE_taskc"))
            .args(&args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("taskc serve runs");
        let mut stderr = BufReader::new(child.stderr.take().unwrap());
        let mut line = String::new();
        stderr.read_line(&mut line).unwrap();
        let address = line
            .trim()
            .strip_prefix("taskc serve: listening on ")
            .unwrap_or_else(|| panic!("{line}"))
            .to_string();
        let client = taskc_serve::client::Client::new(
            child.stdout.take().unwrap(),
            child.stdin.take().unwrap(),
        );
        (Served { child, client }, address)
    }

    fn start_message(token: Option<&str>) -> serde_json::Value {
        let state = vec![
            0.37, -0.73, 0.25, 0.186, 0.0, -0.713, 0.676, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        ];
        let mut message = json!({"type": "start", "frames": valve_frames(5), "state": state});
        if let Some(token) = token {
            message["token"] = json!(token);
        }
        message
    }

    #[test]
    fn a_token_opens_episodes_and_clients_are_bounded() {
        let (dir, model) = valve_model();
        let token = dir.path().join("token");
        std::fs::write(&token, "s3cret-of-the-cell\n").unwrap();
        let (_server, address) = listen(
            &model,
            &[
                "--max-clients",
                "1",
                "--token-file",
                token.to_str().unwrap(),
            ],
        );
        let mut first = connect(&address).unwrap();
        let refused = first.send(&start_message(None)).unwrap();
        assert_eq!(refused["code"], "E0708", "{refused}");
        let refused = first.send(&start_message(Some("s3cret"))).unwrap();
        assert_eq!(refused["code"], "E0708", "{refused}");
        let started = first
            .send(&start_message(Some("s3cret-of-the-cell")))
            .unwrap();
        assert_eq!(started["type"], "started", "{started}");
        // A second client while the first is connected is told so, and disconnected.
        let mut second = connect(&address).unwrap();
        let busy = second.read_line().unwrap().to_string();
        assert!(busy.contains("E0709"), "{busy}");
        // The first client vanishes mid-episode: its place is freed.
        drop(first);
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            let mut third = connect(&address).unwrap();
            // A refused client is told at once; an accepted one answers its start.
            if let Ok(reply) = third.send(&start_message(Some("s3cret-of-the-cell")))
                && reply["type"] == "started"
            {
                break;
            }
            assert!(
                Instant::now() < deadline,
                "the vanished client's place was not freed"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// Two replies agree: the same fields, types and texts, numbers to 1e-6 (the transcript's
/// model is trained again on the machine that replays it).
fn agree(expected: &Value, found: &Value) -> bool {
    match (expected, found) {
        (Value::Number(a), Value::Number(b)) => {
            let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            (a - b).abs() <= 1e-6 * a.abs().max(1.0)
        }
        (Value::Array(a), Value::Array(b)) => {
            a.len() == b.len() && a.iter().zip(b).all(|(a, b)| agree(a, b))
        }
        (Value::Object(a), Value::Object(b)) => {
            a.len() == b.len()
                && a.iter()
                    .zip(b)
                    .all(|((ka, a), (kb, b))| ka == kb && agree(a, b))
        }
        (a, b) => a == b,
    }
}

#[test]
fn the_transcript_of_docs_serve_md_replays_reply_for_reply() {
    let doc = std::fs::read_to_string("docs/serve.md").unwrap();
    let marker = "<!-- transcript: ";
    let at = doc.find(marker).expect("a transcript") + marker.len();
    let task = &doc[at..at + doc[at..].find(" -->").unwrap()];
    let block = &doc[at + doc[at..].find("```text\n").unwrap() + "```text\n".len()..];
    let block = &block[..block.find("```").unwrap()];
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model.json");
    succeed(&["train", task, "-o", model.to_str().unwrap()]);
    let mut served = Served::stdio(task, &model);
    let lines: Vec<&str> = block.lines().collect();
    assert!(lines.len() >= 20, "a transcript of some length");
    for pair in lines.chunks(2) {
        let [sent, replied] = pair else {
            panic!("a message without its reply: {pair:?}")
        };
        let sent = sent.strip_prefix("> ").expect("a client's line");
        let expected: Value =
            serde_json::from_str(replied.strip_prefix("< ").expect("a reply")).unwrap();
        let found: Value = serde_json::from_str(served.client.send_line(sent).unwrap()).unwrap();
        assert!(
            agree(&expected, &found),
            "{sent}\nexpected {expected}\nfound    {found}"
        );
    }
}

#[test]
fn every_serve_code_is_documented() {
    let errors = std::fs::read_to_string("docs/errors.md").unwrap();
    let serve = std::fs::read_to_string("docs/serve.md").unwrap();
    for code in taskc_serve::protocol::CODES {
        assert!(
            errors.contains(&format!("## {code}:")),
            "docs/errors.md has no entry for {code}"
        );
        assert!(serve.contains(code), "docs/serve.md does not name {code}");
    }
}

mod scenes {
    //! The simulated arm as the server's client, in the valve and pick-and-place scenes: the
    //! loop closed through the protocol, with a communication loss and an object moved
    //! mid-motion, judged by the scene's success check.

    use std::path::Path;

    use taskc_compiler::{FsLoader, compile_path};
    use taskc_eval::closed_loop::{ClosedLoop, Perturbation, closed_loop};
    use taskc_runtime::skill;
    use taskc_serve::{Service, Session};
    use taskc_sim::Arm;
    use taskc_sim::scene::Scene;

    fn served(task: &str) -> Service {
        let lowered = compile_path(Path::new(task), &FsLoader)
            .expect("bundled task")
            .lowered
            .expect("the task lowers");
        let model = skill::train(&lowered.plan, &lowered.demonstrations, None)
            .expect("training runs")
            .model;
        Service::new(
            lowered.program,
            model,
            Box::new(|horizon| match horizon {
                2..=1000 => Ok(()),
                _ => Err(format!("{horizon} steps")),
            }),
        )
    }

    fn run(service: &Service, scene: &Scene, perturbation: &Perturbation) -> ClosedLoop {
        let mut session = Session::new(service);
        let mut send = |message: &serde_json::Value| {
            Ok(serde_json::to_value(session.handle(&message.to_string())).unwrap())
        };
        let outcome = closed_loop(
            &service.program,
            scene,
            &Arm::baxter_right(),
            perturbation,
            &mut send,
        )
        .expect("the loop runs");
        assert!(
            outcome.report.success(),
            "{:?}: {}",
            perturbation,
            outcome.report
        );
        outcome
    }

    fn scene(service: &Service) -> Scene {
        Scene::from_plan(service.program.scene.as_ref().expect("a scene"))
    }

    #[test]
    fn the_valve_is_opened_through_the_server_despite_a_communication_loss() {
        let service = served("tasks/valve_sim.task");
        let scene = scene(&service);
        let nominal = run(&service, &scene, &Perturbation::default());
        assert!(nominal.replanned.is_empty());
        assert!(nominal.commands > 100, "{}", nominal.commands);
        let lost = run(
            &service,
            &scene,
            &Perturbation {
                loss: Some((60, 15)),
                moved: None,
            },
        );
        assert_eq!(lost.replanned, vec![(75, "resumed".to_string())]);
        assert_eq!(lost.commands, nominal.commands);
    }

    #[test]
    fn the_object_is_picked_where_it_was_moved_to_mid_motion() {
        let service = served("tasks/pick_place.task");
        let scene = scene(&service);
        let Scene::PickPlace(nominal) = &scene else {
            panic!("the pick-and-place scene")
        };
        let moved = Scene::PickPlace(nominal.with_object([0.03, -0.02, 0.0]));
        let outcome = run(
            &service,
            &scene,
            &Perturbation {
                loss: None,
                moved: Some((20, moved.clone())),
            },
        );
        assert_eq!(outcome.replanned, vec![(20, "frames".to_string())]);
        // Without the new frames, the arm would go to the object's old place.
        let mut session = Session::new(&service);
        let mut send = |message: &serde_json::Value| {
            Ok(serde_json::to_value(session.handle(&message.to_string())).unwrap())
        };
        let blind = closed_loop(
            &service.program,
            &scene,
            &Arm::baxter_right(),
            &Perturbation::default(),
            &mut send,
        )
        .unwrap();
        assert!(
            !moved
                .check(&blind.execution, &Arm::baxter_right())
                .success()
        );
        let both = run(
            &service,
            &scene,
            &Perturbation {
                loss: Some((100, 10)),
                moved: Some((20, moved)),
            },
        );
        assert_eq!(
            both.replanned,
            vec![(20, "frames".to_string()), (110, "resumed".to_string())]
        );
        // The moved object is picked as closely as the unmoved one is without a move.
        let picked = |run: &ClosedLoop| run.report.criterion("picked").expect("a pick").value;
        let nominal = run(&service, &scene, &Perturbation::default());
        assert!(
            picked(&outcome) <= picked(&nominal) + 1e-3,
            "{} {}",
            picked(&outcome),
            picked(&nominal)
        );
    }
}
