"""The Python package against the command line: the same Table I, the same reproduction,
and every error a documented exception with its code."""

import csv
import json
import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest

import taskc

ROOT = pathlib.Path(__file__).resolve().parents[2]
VALVE = ROOT / "tasks" / "valve.task"


def taskc_cli():
    """The command-line binary: $TASKC, else the workspace's build."""
    for candidate in (os.environ.get("TASKC"), ROOT / "target" / "debug" / "taskc", ROOT / "target" / "release" / "taskc"):
        if candidate and pathlib.Path(candidate).exists():
            return str(candidate)
    found = shutil.which("taskc")
    if found is None:
        pytest.skip("no taskc binary: build it with `cargo build`")
    return found


def run_cli(*args):
    done = subprocess.run([taskc_cli(), *map(str, args)], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    return done.stdout


@pytest.fixture(scope="module")
def valve():
    return taskc.Task.load(VALVE)


@pytest.fixture(scope="module")
def model(valve):
    return valve.train()


def test_table_one_equals_the_command_line_bit_for_bit(valve):
    rows = valve.eval()
    cli = json.loads(run_cli("eval", VALVE, "--format", "json"))["rows"]
    strip = lambda rs: [{k: v for k, v in r.items() if k != "train_seconds"} for r in rs]
    assert strip(rows) == strip(cli)


def test_a_cli_model_reproduces_as_taskc_run(tmp_path, valve):
    path = tmp_path / "valve.model.json"
    run_cli("train", VALVE, "-o", path)
    model = taskc.Model.load(path, valve)
    trajectory = model.reproduce(demo=2)
    out = tmp_path / "trajectory.csv"
    run_cli("run", VALVE, "--model", path, "--demo", "2", "-o", out)
    with open(out) as f:
        reader = csv.reader(f)
        header = next(reader)
        values = np.array([[float(v) for v in row] for row in reader])
    assert header == trajectory.columns
    assert trajectory.array.shape == values.shape
    assert np.max(np.abs(trajectory.array - values)) <= 1e-12
    assert list(trajectory.states) == [int(v) for v in values[:, -1]]
    np.testing.assert_allclose(trajectory.forward.sum(axis=1), 1.0, atol=1e-9)


def test_the_model_holds_what_the_file_holds(tmp_path, valve, model):
    assert (model.k, model.dim, model.alpha, model.temporal) == (7, 14, 1.0, "hsmm")
    for frame in model.frame_names:
        means, covariances = model.means(frame), model.covariances(frame)
        assert means.shape == (7, 14) and covariances.shape == (7, 14, 14)
        h, diagonals = model.semi_tied(frame)
        # Eq. 9 at alpha = 1: Sigma_i = H diag(d_i) H^T.
        for i in range(model.k):
            np.testing.assert_allclose(h @ np.diag(diagonals[i]) @ h.T, covariances[i], rtol=1e-9, atol=1e-12)
    assert model.durations().shape == (7, 2)
    np.testing.assert_allclose(model.transitions().sum(axis=1)[:-1], 1.0)
    path = tmp_path / "saved.json"
    model.save(path)
    again = taskc.Model.load(path, valve)
    np.testing.assert_array_equal(again.means(0), model.means(0))


def test_frames_as_arrays_equal_the_demonstration_situation(valve, model):
    """The frames of demonstration 2, given as arrays, adapt and reproduce as the
    demonstration's situation does (from its first state)."""
    with open(ROOT / "data" / "baxter_valve" / "demo_2.csv") as f:
        reader = csv.DictReader(f)
        first = next(reader)
    frames = {}
    for name in model.frame_names:
        p = np.array([float(first[f"{name}.p.{a}"]) for a in "xyz"])
        q = np.array([float(first[f"{name}.q.{a}"]) for a in "wxyz"])
        frames[name] = (p, q)
    start = np.array([float(first[c]) for c in valve.columns + valve._native.rate_columns])
    by_arrays = model.reproduce(frames=frames, start=start, horizon=200)
    by_demo = model.reproduce(demo=2, horizon=200)
    np.testing.assert_allclose(by_arrays.array, by_demo.array, atol=1e-9)
    means, covariances = model.adapt(frames)
    assert means.shape == (7, 14) and covariances.shape == (7, 14, 14)


def test_a_bad_task_file_raises_task_error_with_every_diagnostic(tmp_path):
    bad = tmp_path / "bad.task"
    bad.write_text("task t\ndt = 0.1 s\nmodel { k = 0 }\nstate { p = R3 }\n")
    with pytest.raises(taskc.TaskError) as caught:
        taskc.Task.load(bad)
    error = caught.value
    assert error.code is not None and error.code.startswith("E0")
    assert error.diagnostics and error.diagnostics[0].line >= 1
    assert "bad.task" in str(error)


def test_bad_data_and_arrays_raise_documented_exceptions(tmp_path, valve, model):
    frames = {name: (np.zeros(3), np.array([1.0, 0, 0, 0])) for name in model.frame_names}
    bad_quaternion = dict(frames)
    bad_quaternion[model.frame_names[0]] = (np.zeros(3), np.array([2.0, 0, 0, 0]))
    with pytest.raises(taskc.DataError, match="norm"):
        model.reproduce(frames=bad_quaternion, horizon=50)
    nan = dict(frames)
    nan[model.frame_names[0]] = (np.array([np.nan, 0, 0]), np.array([1.0, 0, 0, 0]))
    with pytest.raises(taskc.DataError, match="finite"):
        model.reproduce(frames=nan, horizon=50)
    with pytest.raises(ValueError, match="values"):
        model.reproduce(frames={**frames, model.frame_names[0]: (np.zeros(2), np.ones(4))}, horizon=50)
    with pytest.raises(ValueError, match="missing"):
        model.reproduce(frames={model.frame_names[0]: frames[model.frame_names[0]]})
    with pytest.raises(ValueError, match="demonstrations 1 to"):
        model.reproduce(demo=99)
    with pytest.raises(ValueError, match="solvers"):
        model.reproduce(demo=1, solver="magic")
    with pytest.raises(ValueError, match="frame"):
        model.means("nowhere")
    with pytest.raises(taskc.ModelError):
        taskc.Model.load(tmp_path / "missing.json")
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    with pytest.raises(taskc.ModelError) as caught:
        taskc.Model.load(broken)
    assert caught.value.code is not None


def test_the_example_runs():
    done = subprocess.run(
        [sys.executable, str(ROOT / "python" / "examples" / "valve.py")],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**os.environ},
    )
    assert done.returncode == 0, done.stderr
    assert "reproduced" in done.stdout


def test_ctrl_c_during_training_raises_keyboard_interrupt(tmp_path):
    """The whole-body task with the row-by-row update and up to 2,000 EM iterations trains
    for half a minute or more; a SIGINT after 0.3 s ends the call at once with
    KeyboardInterrupt, and meanwhile other Python threads run (the timer's does)."""
    import signal
    import threading
    import time

    source = (ROOT / "tasks" / "dance.task").read_text()
    source = source.replace("semi_tied { update = newton }", "semi_tied { update = rows }\n  em { max_iter = 2000 }")
    source = source.replace('"../data/dance/', f'"{ROOT / "data" / "dance"}/')
    slow = tmp_path / "dance.task"
    slow.write_text(source)
    task = taskc.Task.load(slow)
    fired = []

    def interrupt():
        fired.append(time.monotonic())
        os.kill(os.getpid(), signal.SIGINT)

    # Python turns SIGINT into KeyboardInterrupt only when it started with the signal not
    # ignored; a script run in the background (as CI may run this) starts with it ignored,
    # so the handler a terminal session has is installed for the test.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.3, interrupt)
    started = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            task.train()
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert fired, "the timer's thread never ran while training"
    assert time.monotonic() - started < 3.0


def _valve_arrays(numbers):
    """The valve recordings as arrays: values then rates, and each demonstration's frames
    (per step, as the recordings hold them)."""
    demos, frames = [], []
    for number in numbers:
        with open(ROOT / "data" / "baxter_valve" / f"demo_{number}.csv") as f:
            rows = list(csv.DictReader(f))
        columns = ["x", "y", "z", "qw", "qx", "qy", "qz", "dx", "dy", "dz", "dqw", "dqx", "dqy", "dqz"]
        demos.append(np.array([[float(r[c]) for c in columns] for r in rows]))
        per_demo = {}
        for name in ("valve_start", "valve_goal"):
            p = np.array([[float(r[f"{name}.p.{a}"]) for a in "xyz"] for r in rows])
            q = np.array([[float(r[f"{name}.q.{a}"]) for a in "wxyz"] for r in rows])
            per_demo[name] = (p[0], q[0])
        frames.append(per_demo)
    return demos, frames


def test_the_array_route_equals_the_task_file_route(model):
    demos, frames = _valve_arrays([1, 2, 3, 4])
    fitted = taskc.TPSemiTiedHSMM(
        7,
        alpha=1,
        dt=0.1,
        layout=[("position", 3), ("orientation", "quat")],
        frames={"valve_start": "pose", "valve_goal": "pose"},
        init="kbins",
        seed=1,
        cov_reg=1e-4,
        topology="left_right",
        em={"min_iter": 5, "max_iter": 100, "tol": 1e-5},
        semi_tied={"b0": 0.1, "sweeps": 1},
        hsmm={"d_max": "100 steps", "duration_floor": "1 steps"},
        controller={"horizon": "200 steps", "r": 9, "q_reg": 2e-3, "solver": "riccati"},
    ).fit(demos, frames)
    for frame in ("valve_start", "valve_goal"):
        np.testing.assert_array_equal(fitted.model_.means(frame), model.means(frame))
        np.testing.assert_array_equal(fitted.model_.covariances(frame), model.covariances(frame))
    np.testing.assert_array_equal(fitted.model_.durations(), model.durations())
    demos5, frames5 = _valve_arrays([5])
    by_arrays = fitted.reproduce(frames5[0], start=demos5[0][0], horizon=200)
    by_task = model.reproduce(frames=frames5[0], start=demos5[0][0], horizon=200)
    np.testing.assert_array_equal(by_arrays.array[:, 1:], by_task.array[:, 1:])


def test_the_array_route_checks_settings_as_the_task_file_does():
    demos, frames = _valve_arrays([1, 2])
    with pytest.raises(taskc.TaskError) as caught:
        taskc.TPSemiTiedHSMM(0, layout=[("position", 3), ("orientation", "quat")],
                             frames={"valve_start": "pose", "valve_goal": "pose"}).fit(demos, frames)
    assert caught.value.code is not None and "k" in str(caught.value)
    with pytest.raises(taskc.TaskError) as caught:
        taskc.TPSemiTiedHSMM(3, alpha=2.0, layout=[("position", 3), ("orientation", "quat")],
                             frames={"valve_start": "pose", "valve_goal": "pose"}).fit(demos, frames)
    assert "alpha" in str(caught.value)
    with pytest.raises(ValueError, match="columns"):
        taskc.TPSemiTiedHSMM(3, layout=[("position", 3)]).fit([np.zeros((10, 5))])
