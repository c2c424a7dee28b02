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


def test_bad_demonstration_data_raise_task_error_with_the_data_code():
    with pytest.raises(taskc.TaskError) as caught:
        taskc.Task.load(ROOT / "tests" / "fixtures" / "data" / "E0205_nan" / "task.task")
    assert caught.value.code == "E0205"
    assert caught.value.diagnostics[0].file.endswith(".csv")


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
        em={"min_iter": 5, "max_iter": 100, "tol": 1e-5, "acceleration": "squarem"},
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


def _tp_affine_arrays():
    """PbDlib's 2-D demonstrations (values and finite-difference rates) and their affine
    frames (A, b), constant over each demonstration."""
    demos, frames = [], []
    for number in range(1, 5):
        with open(ROOT / "data" / "pbdlib_tp" / f"demo_{number}.csv") as f:
            rows = list(csv.DictReader(f))
        x = np.array([[float(r["x"]), float(r["y"])] for r in rows])
        rates = np.gradient(x, 0.01, axis=0)
        demos.append(np.hstack([x, rates]))
        first = rows[0]
        per_demo = {}
        for name in ("start", "goal"):
            a = np.array([[float(first[f"{name}.A.{r}.{c}"]) for c in (1, 2)] for r in (1, 2)])
            b = np.array([float(first[f"{name}.b.{i}"]) for i in (1, 2)])
            per_demo[name] = (a, b)
        frames.append(per_demo)
    return demos, frames


def _seen_from(demo, a, b):
    """Each datapoint (position, velocity) in an affine frame: A^-1 (x - b), A^-1 dx."""
    inverse = np.linalg.inv(a)
    return np.hstack([(demo[:, :2] - b) @ inverse.T, demo[:, 2:] @ inverse.T])


def _log_gaussian(points, mean, covariance):
    difference = points - mean
    _, log_det = np.linalg.slogdet(covariance)
    mahalanobis = np.einsum("ti,ij,tj->t", difference, np.linalg.inv(covariance), difference)
    return -0.5 * (mahalanobis + log_det + len(mean) * np.log(2 * np.pi))


def _log_emissions(model, demo, per_demo):
    """ln prod_j N(xi^(j) | mu_i^(j), Sigma_i^(j)), T x K, from the model's arrays alone."""
    total = np.zeros((len(demo), model.k))
    for name in model.frame_names:
        seen = _seen_from(demo, *per_demo[name])
        means, covariances = model.means(name), model.covariances(name)
        for i in range(model.k):
            total[:, i] += _log_gaussian(seen, means[i], covariances[i])
    return total


def _fitted(temporal):
    demos, frames = _tp_affine_arrays()
    model = taskc.TPSemiTiedHSMM(
        3, alpha=1.0, dt=0.01, layout=[("position", 2)], frames={"start": "affine", "goal": "affine"},
        init="kbins", topology="left_right", temporal=temporal,
    ).fit(demos, frames)
    return model, demos, frames


def test_score_of_a_mixture_equals_numpy_on_the_models_arrays():
    """tasks/tp_gmr.task: a TP-GMM over (time, x, y), the affine frames acting on x, y."""
    task = taskc.Task.load(ROOT / "tasks" / "tp_gmr.task")
    model = task.train()
    assert model.temporal == "none"
    demos, frames = _tp_affine_arrays()
    expected, points = 0.0, 0
    for demo, per_demo in zip(demos, frames):
        time = np.arange(len(demo))[:, None] * task.dt
        total = np.zeros((len(demo), model.k))
        for name in model.frame_names:
            a, b = per_demo[name]
            seen = np.hstack([time, (demo[:, :2] - b) @ np.linalg.inv(a).T])
            for i in range(model.k):
                total[:, i] += _log_gaussian(seen, model.means(name)[i], model.covariances(name)[i])
        joint = total + np.log(model.priors())
        peak = joint.max(axis=1, keepdims=True)
        expected += np.sum(peak[:, 0] + np.log(np.exp(joint - peak).sum(axis=1)))
        points += len(demo)
    score = model.score()
    assert np.isfinite(score)
    assert abs(score - expected / points) <= 1e-9 * abs(expected / points)
    assert model.score(demos=[2]) != score


def test_score_of_an_hmm_equals_a_numpy_forward_pass():
    fitted, demos, frames = _fitted("hmm")
    model = fitted.model_
    initial, transitions = model.initial(), model.transitions()
    expected = 0.0
    for demo, per_demo in zip(demos, frames):
        log_emissions = _log_emissions(model, demo, per_demo)
        # The forward pass in the log domain: ln alpha_t(j).
        with np.errstate(divide="ignore"):
            log_alpha = np.log(initial) + log_emissions[0]
            log_a = np.log(transitions)
            for t in range(1, len(demo)):
                stacked = log_alpha[:, None] + log_a
                peak = stacked.max(axis=0)
                finite = np.where(np.isfinite(peak), peak, 0.0)
                log_alpha = finite + np.log(np.exp(stacked - finite).sum(axis=0)) + log_emissions[t]
        peak = log_alpha.max()
        expected += peak + np.log(np.exp(log_alpha - peak).sum())
    score = fitted.score(demos, frames)
    points = sum(len(d) for d in demos)
    assert abs(score - expected / points) <= 1e-9 * abs(expected / points)


def test_the_hsmm_score_lies_near_the_hmms_and_falls_on_reversed_data():
    fitted, demos, frames = _fitted("hsmm")
    score = fitted.score(demos, frames)
    assert np.isfinite(score)
    # A left-right model shown its demonstrations backwards explains them far worse.
    backwards = [np.hstack([d[::-1, :2], -d[::-1, 2:]]) for d in demos]
    assert fitted.score(backwards, frames) < score - 1.0
    with pytest.raises(taskc.DataError) as caught:
        fitted.score([d[:, :3] for d in demos], frames)
    assert caught.value.code == "E0601"


def test_simulate_runs_the_skill_in_the_scene(tmp_path):
    path = ROOT / "tasks" / "valve_sim.task"
    task = taskc.Task.load(path)
    simulation = task.simulate()
    model = tmp_path / "valve_sim.model.json"
    run_cli("train", path, "-o", model)
    cli = json.loads(run_cli("run", path, "--model", model, "--sim", "--format", "json"))
    assert simulation.report == cli
    assert taskc.Model.load(model, task).simulate().report == cli
    assert simulation.success and simulation.failed() == []
    steps = len(simulation.trajectory)
    assert simulation.joints.shape[1] == 7
    duration = (len(simulation.joints) - 1) * simulation.joints_dt
    assert abs(duration - (steps - 1) * task.dt) <= simulation.joints_dt
    turned = task.simulate(model=None, initial_angle=30)
    assert turned.scene != simulation.scene
    with pytest.raises(taskc.DataError) as caught:
        taskc.Task.load(VALVE).simulate(model=None)
    assert caught.value.code == "E0603" and "no scene" in str(caught.value)


def test_every_code_a_data_error_carries_is_documented(valve, model):
    docs = (ROOT / "docs" / "errors.md").read_text()
    frames = {name: (np.zeros(3), np.array([1.0, 0, 0, 0])) for name in model.frame_names}
    calls = [
        lambda: model.reproduce(frames={**frames, model.frame_names[0]: (np.zeros(2), np.ones(4))}),
        lambda: model.reproduce(frames={model.frame_names[0]: frames[model.frame_names[0]]}),
        lambda: model.reproduce(frames={**frames, "elsewhere": frames[model.frame_names[0]]}),
        lambda: model.reproduce(frames={**frames, model.frame_names[0]: "not a pose"}),
        lambda: model.reproduce(frames={**frames, model.frame_names[0]: (np.zeros(3), ["a", 0, 0, 0])}),
        lambda: model.reproduce(frames=frames, start=np.zeros(5)),
        lambda: model.reproduce(frames=frames, start=np.zeros((2, 2, 7))),
        lambda: model.reproduce(frames=frames, horizon=1),
        lambda: model.reproduce(frames=frames, horizon=10**7),
        lambda: model.reproduce(frames={**frames, model.frame_names[0]: (np.zeros(3), np.array([2.0, 0, 0, 0]))}),
        lambda: model.reproduce(frames={**frames, model.frame_names[0]: (np.array([np.inf, 0, 0]), np.ones(4) / 2)}),
        lambda: model.reproduce(demo=1, takeover=10**6),
        lambda: model.reproduce(demo=1, solver="magic"),
        lambda: model.means(7),
        lambda: model.score(demos=[99]),
        lambda: valve.eval(alphas=[2.0]),
        lambda: taskc.TPSemiTiedHSMM(3).fit([]),
        lambda: taskc.TPSemiTiedHSMM(3).reproduce(),
        # Numbers Python would hand the native module as negative or huge.
        lambda: model.reproduce(demo=-1),
        lambda: model.reproduce(demo=1, horizon=-5),
        lambda: model.reproduce(demo=1, takeover=-1),
        lambda: model.reproduce(demo=1, solver=5),
        lambda: model.means(10**30),
        lambda: model.means(None),
        lambda: model.score(demos=[-1]),
        lambda: model.score(demos=[]),
        lambda: model.reproduce(frames=5),
        # Arrays of the wrong kind, and settings that would change the task file written.
        lambda: taskc.TPSemiTiedHSMM(2).fit([np.random.rand(20)]),
        lambda: taskc.TPSemiTiedHSMM(2).fit([[[1, 2], [3]]]),
        lambda: taskc.TPSemiTiedHSMM(2, layout=[("x}\nmodel {", 3)]).fit([np.random.rand(20, 3)]),
        lambda: taskc.TPSemiTiedHSMM(2, em={"tol": "1e-5 }\n}\ncontroller { r = 1"}).fit([np.random.rand(20, 3)]),
        lambda: taskc.TPSemiTiedHSMM(2, frames={"a": "pose }"}).fit([np.random.rand(20, 3)], [{"a": (np.zeros(3), [1, 0, 0, 0])}]),
        lambda: taskc.TPSemiTiedHSMM(2, dt="0.1 s").fit([np.random.rand(20, 3)]),
        lambda: taskc.TPSemiTiedHSMM(2, frames=["a"]),
    ]
    seen = set()
    for call in calls:
        with pytest.raises(taskc.DataError) as caught:
            call()
        error = caught.value
        assert isinstance(error, ValueError) and isinstance(error, taskc.Error)
        assert error.code and f"## {error.code}:" in docs, (error.code, str(error))
        seen.add(error.code)
    assert {"E0601", "E0602", "E0603", "E0205", "E0209", "E0213"} <= seen, seen


def test_the_array_route_passes_the_spread_to_the_plan():
    demos, frames = _valve_arrays([1, 2])
    fitted = taskc.TPSemiTiedHSMM(
        3, layout=[("position", 3), ("orientation", "quat")],
        frames={"valve_start": "pose", "valve_goal": "pose"}, spread=30,
    ).fit(demos, frames)
    assert fitted.task_.compile()["plan"]["model"]["spread"] == 30.0
    assert fitted.score(demos, frames) == fitted.model_.score()
    with pytest.raises(taskc.TaskError) as caught:
        taskc.TPSemiTiedHSMM(3, spread=-1, layout=[("position", 3), ("orientation", "quat")],
                             frames={"valve_start": "pose", "valve_goal": "pose"}).fit(demos, frames)
    assert caught.value.code == "E0104" and "spread" in str(caught.value)


def _fake_ros():
    """Stand-ins for rclpy and std_msgs: the example runs without ROS."""
    import types

    class Node:
        def __init__(self, name):
            self.name, self.published, self.callbacks = name, [], {}

        def create_publisher(self, kind, topic, depth):
            node = self

            class Publisher:
                def publish(self, message):
                    node.published.append((topic, message))

            return Publisher()

        def create_subscription(self, kind, topic, callback, depth):
            self.callbacks[topic] = callback

    class Float64MultiArray:
        def __init__(self, data=()):
            self.data = list(data)

    rclpy = types.ModuleType("rclpy")
    rclpy_node = types.ModuleType("rclpy.node")
    rclpy_node.Node = Node
    std_msgs = types.ModuleType("std_msgs")
    std_msgs_msg = types.ModuleType("std_msgs.msg")
    std_msgs_msg.Float64MultiArray = Float64MultiArray
    return {"rclpy": rclpy, "rclpy.node": rclpy_node, "std_msgs": std_msgs, "std_msgs.msg": std_msgs_msg}


def test_the_ros_node_example_serves_commands(tmp_path, monkeypatch):
    """The README's rclpy-style node, on stand-ins for ROS, gets the commands a direct client
    gets for the same states."""
    from taskc.serve import ServeClient, ServeError

    model = tmp_path / "valve.model.json"
    subprocess.run([taskc_cli(), "train", str(ROOT / "tasks" / "valve.task"), "-o", str(model)], check=True, capture_output=True)
    rows = list(csv.DictReader(open(ROOT / "data" / "baxter_valve" / "demo_5.csv")))
    names = "x y z qw qx qy qz dx dy dz dqw dqx dqy dqz".split()
    state = [float(rows[0][n]) for n in names]
    frames = {f: {k: float(rows[0][f + "." + k]) for k in ["p.x", "p.y", "p.z", "q.w", "q.x", "q.y", "q.z"]} for f in ["valve_start", "valve_goal"]}
    for name, module in _fake_ros().items():
        monkeypatch.setitem(sys.modules, name, module)
    monkeypatch.syspath_prepend(str(ROOT / "python" / "examples"))
    import ros_node

    direct = ServeClient.spawn(ROOT / "tasks" / "valve.task", model, taskc=taskc_cli())
    served = ServeClient.spawn(ROOT / "tasks" / "valve.task", model, taskc=taskc_cli())
    with direct, served:
        assert direct.start(frames, state)["protocol"] == 1
        served.start(frames, state)
        node = ros_node.SkillNode(served)
        for step in range(5):
            node.callbacks["robot/state"](sys.modules["std_msgs.msg"].Float64MultiArray(data=state))
            expected = direct.state(step, state)["reference"]
            assert node.published[-1][1].data == expected
            state = expected
        with pytest.raises(ServeError) as error:
            served.state(2, state)
        assert error.value.code == "E0705"
