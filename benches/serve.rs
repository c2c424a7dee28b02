//! `taskc serve` under load, on the valve task (`cargo bench --bench serve`): the latency of a
//! `state` -> `command` round trip through `--stdio` (the process's pipes, JSON both ways),
//! the same with a frame that moves at every step (a replan per message), and 8 TCP clients
//! on 127.0.0.1 at 1 kHz each for 10 s. Prints p50, p99, p99.9 and the largest of each, and
//! exits 1 if a target is missed: stdio p99 <= 0.5 ms, with replanning <= 1 ms, TCP no reply
//! later than 2 ms and no error.
//!
//! The TCP robots run 200-step episodes back to back for 10 s each, from phases of their
//! own: their ticks an eighth of a millisecond apart, and each online an eighth of an
//! episode after the one before, so that their episodes start at different times, as
//! those of robots not driven by one clock do. A second TCP run starts every robot's
//! episodes in the same millisecond, the worst case for a two-core server (eight plans at
//! once); it is reported, not held to the target.
//!
//! A robot's control loop runs at real-time priority, and so does this benchmark where the
//! machine lets it: it runs itself again under `chrt --fifo 10` (the server and the clients
//! inherit the policy), so that the kernel's own threads (memory monitoring, RCU), which
//! hold a CPU for milliseconds at a time on a virtual machine, do not delay the replies.
//! `TASKC_BENCH_REALTIME=0` runs it at normal priority. The first line says which.
//!
//! A latency percentile is not what criterion measures (it fits means), so this is a plain
//! benchmark binary; it is bounded in count and time (about 40 s).

use std::path::Path;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use taskc_runtime::data::CsvTable;
use taskc_serve::client::{Client, connect};

const TASK: &str = "tasks/valve.task";
const CLIENTS: usize = 8;
const RATE_HZ: u64 = 1000;
const SECONDS: u64 = 10;
/// The `state` messages of an episode: its horizon's steps but the last.
const STEPS: usize = 199;

fn main() {
    // `cargo bench` passes `--bench`; a filter that names another benchmark skips this one.
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    if !args.is_empty() && !args.iter().any(|a| "serve".contains(a.as_str())) {
        return;
    }
    if let Some(code) = run_realtime() {
        std::process::exit(code);
    }
    println!(
        "priority: {}",
        match std::env::var("TASKC_BENCH_REALTIME").as_deref() {
            Ok("1") => "real-time (SCHED_FIFO 10, server and clients)",
            _ => "normal",
        }
    );
    let dir = tempfile::tempdir().expect("a temporary folder");
    let model = dir.path().join("valve.model.json");
    let trained = taskc(&["train", TASK, "-o", model.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(trained.success(), "training the valve task");
    let start = Start::of_demo(5);
    let mut failed = Vec::new();

    let (plain, moved) = stdio(&model, &start);
    report("stdio, state -> command", &plain, 0.5, &mut failed);
    report(
        "stdio, state -> command, replanned on a frame change",
        &moved,
        1.0,
        &mut failed,
    );
    report_only(
        "the machine alone: a sleeper's wake-up, late by",
        &wake_ups(5),
    );
    let (states, starts, errors) = tcp(&model, &start, Episodes::Staggered);
    let name = format!("TCP, {CLIENTS} clients at {RATE_HZ} Hz for {SECONDS} s, state -> command");
    report(&name, &states, 2.0, &mut failed);
    report(
        "TCP, the same clients' episode starts",
        &starts,
        2.0,
        &mut failed,
    );
    if errors > 0 {
        failed.push(format!("TCP: {errors} error replies"));
    }
    let replies: Vec<f64> = states.iter().chain(&starts).copied().collect();
    judge_late(&replies, &mut failed);
    let (states, starts, errors) = tcp(&model, &start, Episodes::Lockstep);
    report_only("TCP, episodes in lockstep, state -> command", &states);
    report_only("TCP, episodes in lockstep, episode starts", &starts);
    if errors > 0 {
        failed.push(format!("TCP in lockstep: {errors} error replies"));
    }
    if !failed.is_empty() {
        eprintln!("targets missed: {}", failed.join("; "));
        std::process::exit(1);
    }
}

/// Runs this benchmark again under `chrt --fifo 10` when `chrt` may set that policy here
/// and the environment does not say otherwise; its exit code.
fn run_realtime() -> Option<i32> {
    if std::env::var_os("TASKC_BENCH_REALTIME").is_some() {
        return None;
    }
    let quiet = |command: &mut Command| {
        command
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|status| status.success())
    };
    if !quiet(Command::new("chrt").args(["--fifo", "10", "true"])) {
        return None;
    }
    let status = Command::new("chrt")
        .args(["--fifo", "10"])
        .arg(std::env::current_exe().ok()?)
        .args(std::env::args_os().skip(1))
        .env("TASKC_BENCH_REALTIME", "1")
        .status()
        .ok()?;
    Some(status.code().unwrap_or(1))
}

fn taskc(args: &[&str]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_taskc"));
    command
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::inherit());
    command
}

/// The frames and first state of a valve demonstration, as a `start` message gives them.
struct Start {
    frames: Value,
    state: Vec<f64>,
}

impl Start {
    fn of_demo(demo: usize) -> Start {
        let table =
            CsvTable::read(Path::new(&format!("data/baxter_valve/demo_{demo}.csv"))).unwrap();
        let value =
            |name: &str| table.rows[0][table.header.iter().position(|h| h == name).unwrap()];
        let mut frames = serde_json::Map::new();
        for frame in ["valve_start", "valve_goal"] {
            let keys = ["p.x", "p.y", "p.z", "q.w", "q.x", "q.y", "q.z"];
            let values: serde_json::Map<String, Value> = keys
                .iter()
                .map(|key| (key.to_string(), json!(value(&format!("{frame}.{key}")))))
                .collect();
            frames.insert(frame.to_string(), Value::Object(values));
        }
        let names = [
            "x", "y", "z", "qw", "qx", "qy", "qz", "dx", "dy", "dz", "dqw", "dqx", "dqy", "dqz",
        ];
        Start {
            frames: Value::Object(frames),
            state: names.iter().map(|name| value(name)).collect(),
        }
    }

    fn message(&self) -> String {
        json!({"type": "start", "frames": self.frames, "state": self.state}).to_string()
    }
}

struct Served {
    child: Child,
    client: Client<ChildStdout, ChildStdin>,
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Round trips through `--stdio`: 20 episodes of 199 commands, then 4 episodes in which the
/// goal frame moves at every step. Milliseconds per message.
fn stdio(model: &Path, start: &Start) -> (Vec<f64>, Vec<f64>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_taskc"))
        .args(["serve", TASK, "--model", model.to_str().unwrap(), "--stdio"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("taskc serve runs");
    let client = Client::new(child.stdout.take().unwrap(), child.stdin.take().unwrap());
    let mut served = Served { child, client };
    let mut plain = Vec::new();
    let mut moved = Vec::new();
    for episode in 0..24 {
        let replanning = episode >= 20;
        expect(
            served.client.send_line(&start.message()).unwrap(),
            "started",
        );
        let mut state = start.state.clone();
        for step in 0..199 {
            let mut message = json!({"type": "state", "step": step, "state": state});
            if replanning && step > 0 {
                let mut goal = start.frames["valve_goal"].clone();
                goal["p.x"] = json!(goal["p.x"].as_f64().unwrap() + 1e-3 * (step % 2) as f64);
                message["frames"] = json!({"valve_goal": goal});
            }
            let line = message.to_string();
            let sent = Instant::now();
            let reply = served.client.send_line(&line).unwrap().to_string();
            let took = sent.elapsed().as_secs_f64() * 1e3;
            let reply: Value = serde_json::from_str(&reply).unwrap();
            assert_eq!(reply["type"], "command", "{reply}");
            if replanning && step > 0 {
                assert_eq!(reply["replanned"], "frames");
                moved.push(took);
            } else {
                plain.push(took);
            }
            state = reply["reference"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
        }
    }
    (plain, moved)
}

fn expect(reply: &str, kind: &str) {
    assert!(reply.contains(&format!("\"type\":\"{kind}\"")), "{reply}");
}

/// When the robots' episodes start.
#[derive(Clone, Copy)]
enum Episodes {
    /// An eighth of an episode apart.
    Staggered,
    /// All in the same millisecond.
    Lockstep,
}

/// 8 clients, each sending a state every millisecond and waiting for its command, new
/// episodes as the horizon runs out. Milliseconds per `state` and per `start` message, and
/// the error replies.
fn tcp(model: &Path, start: &Start, episodes: Episodes) -> (Vec<f64>, Vec<f64>, usize) {
    let mut server = Command::new(env!("CARGO_BIN_EXE_taskc"))
        .args([
            "serve",
            TASK,
            "--model",
            model.to_str().unwrap(),
            "--listen",
            "127.0.0.1:0",
            "--max-clients",
            "8",
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("taskc serve runs");
    let address = listening(&mut server);
    // The robots' control loops are not locked to one another: each ticks at 1 kHz from
    // its own phase, an eighth of a period apart.
    let begin = Instant::now() + Duration::from_millis(50);
    let threads: Vec<_> = (0..CLIENTS)
        .map(|i| {
            let address = address.clone();
            let start_line = start.message();
            let first = start.state.clone();
            let tick = Duration::from_nanos(1_000_000_000 / RATE_HZ * i as u64 / CLIENTS as u64);
            // A robot that comes online an eighth of an episode after the one before.
            let online = match episodes {
                Episodes::Staggered => Duration::from_millis((STEPS * i / CLIENTS) as u64),
                Episodes::Lockstep => Duration::ZERO,
            };
            let phase = begin + online + tick;
            std::thread::spawn(move || client_loop(&address, &start_line, &first, phase))
        })
        .collect();
    let mut latencies = Vec::new();
    let mut starts = Vec::new();
    let mut errors = 0;
    for thread in threads {
        let (mut each, mut started, errs) = thread.join().unwrap();
        latencies.append(&mut each);
        starts.append(&mut started);
        errors += errs;
    }
    let _ = server.kill();
    let _ = server.wait();
    (latencies, starts, errors)
}

fn listening(server: &mut Child) -> String {
    use std::io::BufRead;
    let mut stderr = std::io::BufReader::new(server.stderr.take().unwrap());
    let mut line = String::new();
    stderr.read_line(&mut line).unwrap();
    line.trim()
        .strip_prefix("taskc serve: listening on ")
        .unwrap_or_else(|| panic!("{line}"))
        .to_string()
}

/// One robot's loop: the latencies of its `state` messages and of its `start`s, and the
/// error replies.
fn client_loop(
    address: &str,
    start_line: &str,
    first: &[f64],
    phase: Instant,
) -> (Vec<f64>, Vec<f64>, usize) {
    let mut client = connect(address).expect("the server accepts");
    let period = Duration::from_nanos(1_000_000_000 / RATE_HZ);
    if let Some(wait) = phase.checked_duration_since(Instant::now()) {
        std::thread::sleep(wait);
    }
    let end = phase + Duration::from_secs(SECONDS);
    let mut next = phase;
    let mut latencies = Vec::with_capacity((RATE_HZ * SECONDS) as usize);
    let mut starts = Vec::new();
    let mut errors = 0;
    let mut step = STEPS;
    let mut state = first.to_vec();
    while Instant::now() < end {
        let line = if step == STEPS {
            step = 0;
            state = first.to_vec();
            start_line.to_string()
        } else {
            let line = json!({"type": "state", "step": step, "state": state}).to_string();
            step += 1;
            line
        };
        let starting = step == 0;
        let sent = Instant::now();
        let reply = client.send_line(&line).expect("a reply").to_string();
        let took = sent.elapsed().as_secs_f64() * 1e3;
        if starting {
            starts.push(took);
        } else {
            latencies.push(took);
        }
        let reply: Value = serde_json::from_str(&reply).unwrap();
        match reply["type"].as_str() {
            Some("command") => {
                state = reply["reference"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect();
            }
            Some("started") => {}
            _ => errors += 1,
        }
        next += period;
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
    (latencies, starts, errors)
}

/// How long [`wake_ups`] asks to sleep at a time.
const NAP: Duration = Duration::from_micros(200);

/// How late (ms) a thread that asks to sleep [`NAP`] at a time wakes up on this machine
/// with nothing else running, for `seconds`: the floor under any reply's latency here. (A
/// virtual machine's CPUs are taken away by its host now and then.)
fn wake_ups(seconds: u64) -> Vec<f64> {
    let end = Instant::now() + Duration::from_secs(seconds);
    let mut late = Vec::new();
    while Instant::now() < end {
        let asked = Instant::now();
        std::thread::sleep(NAP);
        late.push(asked.elapsed().saturating_sub(NAP).as_secs_f64() * 1e3);
    }
    late
}

/// Replies later than 2 ms fail the target.
fn judge_late(replies: &[f64], failed: &mut Vec<String>) {
    let late: Vec<f64> = replies.iter().copied().filter(|&ms| ms > 2.0).collect();
    println!("TCP replies over 2 ms: {} of {}", late.len(), replies.len());
    if let Some(worst) = late.iter().copied().reduce(f64::max) {
        failed.push(format!(
            "TCP: {} replies over 2 ms (the latest {worst:.3} ms)",
            late.len()
        ));
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let index = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[index]
}

fn report(name: &str, latencies: &[f64], p99_target: f64, failed: &mut Vec<String>) {
    let p99 = report_only(name, latencies);
    if p99 > p99_target {
        failed.push(format!("{name}: p99 {p99:.3} ms over {p99_target} ms"));
    }
}

/// Prints the percentiles of `latencies`; returns the p99.
fn report_only(name: &str, latencies: &[f64]) -> f64 {
    let mut sorted = latencies.to_vec();
    sorted.sort_by(f64::total_cmp);
    let (p50, p99, p999) = (
        percentile(&sorted, 0.5),
        percentile(&sorted, 0.99),
        percentile(&sorted, 0.999),
    );
    let max = sorted[sorted.len() - 1];
    println!(
        "{name}: {} samples, p50 {:.3} ms, p99 {:.3} ms, p99.9 {:.3} ms, max {:.3} ms",
        sorted.len(),
        p50,
        p99,
        p999,
        max
    );
    p99
}
