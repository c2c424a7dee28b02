"""taskc: learn robot manipulation skills from demonstrations.

A task-parameterized semi-tied hidden semi-Markov model (Tanwani & Calinon, RA-L 2016)
learned from demonstrations, reproduced in new situations with linear quadratic tracking.

    import taskc
    task = taskc.Task.load("tasks/valve.task")
    model = task.train()
    trajectory = model.reproduce(demo=5)
    trajectory.array          # T x C, the columns of `taskc run`'s trajectory file

Frames are given by name, each as NumPy arrays: a pose as ``(position (3,), quaternion
(4,) w-first)``, a planar pose as ``(position (2,), theta)``, an affine frame as ``(A (d, d),
b (d,))``; with a leading axis of T steps for frames that move.
"""

import json as _json

import numpy as _np

from ._taskc import (
    DataError,
    Diagnostic,
    Error,
    ModelError,
    RunError,
    TaskError,
    TrainError,
    Trajectory,
)
from ._errors import _count, _data_error, _frame_key
from ._taskc import Model as _Model
from ._taskc import Task as _Task

__all__ = [
    "TPSemiTiedHSMM",
    "DataError",
    "Diagnostic",
    "Error",
    "Model",
    "ModelError",
    "RunError",
    "Simulation",
    "Task",
    "TaskError",
    "TrainError",
    "Trajectory",
]


def _floats(name, kind, part, value):
    try:
        return _np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise _data_error("E0601", f"frame `{name}` ({kind}): its {part} is not an array of numbers") from None


def _frame_values(name, kind, columns, value):
    """One frame's values as rows (steps) of its columns, in the columns' order."""
    parts_of = {"pose": ("position", "quaternion"), "pose2": ("position", "theta")}.get(kind, ("A", "b"))
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise _data_error(
            "E0601", f"frame `{name}` ({kind}): give it as a pair ({parts_of[0]}, {parts_of[1]})"
        )
    first, second = (_floats(name, kind, part, v) for part, v in zip(parts_of, value))
    if kind == "pose":
        parts = [first, second]
    elif kind == "pose2":
        parts = [first, second[..., None]]
    else:
        if first.ndim < 2:
            raise _data_error("E0601", f"frame `{name}` (affine): A must be a d x d matrix, or T x d x d")
        parts = [second, first.reshape(first.shape[:-2] + (-1,))]
    if any(p.ndim not in (1, 2) for p in parts) or len({p.ndim for p in parts}) != 1:
        raise _data_error(
            "E0601",
            f"frame `{name}` ({kind}): give its parts as arrays of one value each, "
            "or with a leading axis of steps for all of them",
        )
    rows = _np.concatenate([_np.atleast_2d(p) for p in parts], axis=1)
    if rows.shape[1] != len(columns):
        raise _data_error(
            "E0601",
            f"frame `{name}` ({kind}): {rows.shape[1]} values, but it has {len(columns)} "
            f"({', '.join(columns)})",
        )
    return rows


def _frames_table(task_frames, frames):
    """The frames a user gives (a dict by name, or a list in the task's order) as the
    header and rows of a frames file; a constant frame is repeated over the steps."""
    needed = [(n, k, c) for n, k, c in task_frames if c]
    if not isinstance(frames, (dict, list, tuple)):
        raise _data_error(
            "E0602",
            f"frames are given as a dict by name, or a list in the task's order, not {type(frames).__name__}",
        )
    if isinstance(frames, dict):
        unknown = set(frames) - {n for n, _, _ in task_frames}
        if unknown:
            raise _data_error(
                "E0602",
                f"no frame named {', '.join(sorted(unknown))}; the task's frames are "
                f"{', '.join(n for n, _, _ in task_frames)}"
            )
        missing = [n for n, _, _ in needed if n not in frames]
        if missing:
            raise _data_error("E0602", f"the frames {', '.join(missing)} are missing")
        values = [frames[n] for n, _, _ in needed]
    else:
        values = list(frames)
        if len(values) != len(needed):
            raise _data_error(
                "E0602",
                f"{len(values)} frames given; the task needs {len(needed)} "
                f"({', '.join(n for n, _, _ in needed)})"
            )
    blocks = [_frame_values(n, k, c, v) for (n, k, c), v in zip(needed, values)]
    steps = max((b.shape[0] for b in blocks), default=1)
    for (n, _, _), b in zip(needed, blocks):
        if b.shape[0] not in (1, steps):
            raise _data_error("E0601", f"frame `{n}` has {b.shape[0]} steps, others {steps}")
    rows = [b if b.shape[0] == steps else _np.repeat(b, steps, axis=0) for b in blocks]
    header = [c for _, _, cols in needed for c in cols]
    table = _np.concatenate(rows, axis=1) if rows else _np.zeros((1, 0))
    return header, _np.ascontiguousarray(table, dtype=float)


def _solver_name(solver):
    if solver is not None and not isinstance(solver, str):
        raise _data_error("E0603", f"solver is a name (riccati, batch or qp), not {solver!r}")


class Task:
    """A task file compiled with its demonstrations: ``Task.load(path)``."""

    def __init__(self, native):
        self._native = native

    @classmethod
    def load(cls, path):
        """Checks and compiles the task file; raises TaskError with every diagnostic."""
        return cls(_Task.load(str(path)))

    name = property(lambda self: self._native.name, doc="The task's name.")
    dt = property(lambda self: self._native.dt, doc="The time step in seconds.")
    columns = property(lambda self: self._native.columns, doc="A datapoint's value columns.")
    demonstrations = property(
        lambda self: self._native.demonstrations, doc="The demonstrations' numbers."
    )

    def frames(self):
        """The task's frames: (name, kind, columns); a fixed frame has no columns."""
        return self._native.frames()

    def check(self):
        """The task file's warnings (errors were raised by ``load``)."""
        return self._native.check()

    def compile(self):
        """The training plan and reproduction program: ``taskc compile --format json``."""
        return _json.loads(self._native.compile_json())

    def train(self, alpha=None, progress=False):
        """Trains on the training split; Ctrl-C raises KeyboardInterrupt."""
        return Model(self._native.train(alpha, progress), self)

    def simulate(self, model=None, initial_angle=None, horizon=None, solver=None):
        """The skill in the task's scene (``taskc run --sim``): reproduced with ``model``
        (default: trained now), executed by the simulated arm and checked. ``initial_angle``
        (degrees) turns the valve's start; returns a ``Simulation``."""
        if model is None:
            model = self.train()
        return model.simulate(initial_angle=initial_angle, horizon=horizon, solver=solver)

    def eval(self, alphas=(0.0, 0.5, 1.0)):
        """Table I: the rows of ``taskc eval --format json``."""
        return _json.loads(self._native.eval_json([float(a) for a in alphas]))["rows"]

    def __repr__(self):
        return repr(self._native)


class Model:
    """A trained skill: from ``Task.train`` or ``Model.load(path, task)``."""

    def __init__(self, native, task=None):
        self._native = native
        self._task = task

    @classmethod
    def load(cls, path, task=None):
        """Reads a model file; with ``task`` (a Task or a task file's path) it is checked
        against the task and can adapt and reproduce."""
        if isinstance(task, (str, bytes)) or hasattr(task, "__fspath__"):
            task = Task.load(task)
        native_task = task._native if isinstance(task, Task) else None
        return cls(_Model.load(str(path), native_task), task)

    def save(self, path):
        """Writes the model file atomically."""
        self._native.save(str(path))

    k = property(lambda self: self._native.k, doc="K, the number of components.")
    dim = property(lambda self: self._native.dim, doc="D, a datapoint's dimension.")
    alpha = property(lambda self: self._native.alpha, doc="The tying factor.")
    temporal = property(lambda self: self._native.temporal, doc="none, hmm or hsmm.")
    frame_names = property(lambda self: self._native.frames, doc="The frames, in order.")

    def priors(self):
        return self._native.priors()

    def means(self, frame=0):
        """K x D means in frame ``frame`` (a name or an index)."""
        return self._native.means(_frame_key(frame))

    def covariances(self, frame=0):
        """K x D x D covariances in frame ``frame`` (Eq. 10)."""
        return self._native.covariances(_frame_key(frame))

    def semi_tied(self, frame=0):
        """(H, diagonals) of frame ``frame`` (Eq. 9), or None for alpha = 0."""
        return self._native.semi_tied(_frame_key(frame))

    def durations(self):
        """Each state's (mean, std) duration in steps, K x 2; None without an HSMM."""
        return self._native.durations()

    def initial(self):
        """The initial state probabilities (K,); None for a mixture."""
        return self._native.initial()

    def transitions(self):
        """K x K transitions (the HSMM's without self-transitions, or the HMM's)."""
        return self._native.transitions()

    def score(self, demos=None):
        """The mean log-likelihood per datapoint of the task's demonstrations ``demos``
        (their numbers; default all) under the model: of the mixture, the HMM's forward
        pass, or the HSMM's explicit-duration forward pass."""
        if self._task is None:
            raise _data_error("E0603", "score needs the task: load the model with Model.load(path, task)")
        numbers = None if demos is None else [_count("a demonstration's number", d, False) for d in demos]
        if numbers == []:
            raise _data_error("E0603", "score needs at least one demonstration's number (or none, for all)")
        total, points = self._native.log_likelihood_of(self._task._native, numbers)
        return total / points

    def simulate(self, initial_angle=None, horizon=None, solver=None):
        """Reproduces the skill in the task's scene, executes it on the simulated arm and
        checks it (``taskc run --sim``); returns a ``Simulation``."""
        if self._task is None:
            raise _data_error("E0603", "simulate needs the task: load the model with Model.load(path, task)")
        try:
            angle = None if initial_angle is None else float(initial_angle)
        except (TypeError, ValueError):
            raise _data_error("E0603", f"initial_angle must be a number of degrees, not {initial_angle!r}") from None
        horizon = _count("horizon", horizon)
        _solver_name(solver)
        report, trajectory, joints, dt = self._native.simulate_json(angle, horizon, solver)
        return Simulation(_json.loads(report), trajectory, joints, dt)

    def _table(self, frames):
        if self._task is None:
            raise _data_error("E0603", "this needs the task: load the model with Model.load(path, task)")
        return _frames_table(self._task.frames(), frames)

    def adapt(self, frames):
        """The components adapted to ``frames`` by the product of Gaussians (Eq. 14):
        (means K x D, covariances K x D x D), at the frames' first step."""
        header, rows = self._table(frames)
        return self._native.adapt_rows(header, rows[:1])

    def reproduce(self, frames=None, start=None, horizon=None, solver=None, takeover=None, demo=None):
        """Reproduces the skill in the situation ``frames`` (from ``start``: a state, or
        the motion so far as rows; default the model's start) or in demonstration
        ``demo``'s (its first ``takeover`` steps observed); over ``horizon`` steps."""
        demo, takeover, horizon = _count("demo", demo), _count("takeover", takeover), _count("horizon", horizon)
        _solver_name(solver)
        if demo is not None:
            if frames is not None or start is not None:
                raise _data_error("E0603", "give the situation as `demo` or as `frames` (and `start`), not both")
            return self._native.reproduce_with(
                demo=demo, takeover=takeover, horizon=horizon, solver=solver
            )
        if frames is None:
            raise _data_error("E0603", "give the situation: frames=... or demo=N")
        if self._task is None:
            raise _data_error("E0603", "reproduce needs the task: load the model with Model.load(path, task)")
        header, rows = self._table(frames)
        start_table = None
        if start is not None:
            states = _np.atleast_2d(_floats("start", "state", "value", start))
            if states.ndim != 2:
                raise _data_error("E0601", "start must be one state, or the motion so far as rows of states")
            columns = self._task.columns
            with_rates = columns + self._task._native.rate_columns
            if states.shape[1] == len(columns):
                start_table = (columns, _np.ascontiguousarray(states))
            elif states.shape[1] == len(with_rates) and len(with_rates) > len(columns):
                start_table = (with_rates, _np.ascontiguousarray(states))
            else:
                raise _data_error(
                    "E0601",
                    f"start has {states.shape[1]} values a row; the task's state has "
                    f"{len(columns)} ({', '.join(columns)}), or {len(with_rates)} with its rates"
                )
        return self._native.reproduce_with(
            frames=(header, rows),
            start=start_table,
            takeover=takeover,
            horizon=horizon,
            solver=solver,
        )

    def __repr__(self):
        return repr(self._native)


class Simulation:
    """A run in the task's scene: ``success``, ``criteria`` (each a dict of name, passed,
    value, limit, at_least, unit), ``report`` (the JSON of ``taskc run --sim --format
    json`` as a dict), ``trajectory`` (the reproduction), ``joints`` (N x 7, the arm's
    joint angles in radians) and ``joints_dt`` (their time step: the arm executes the
    motion at finer steps than the task's)."""

    def __init__(self, report, trajectory, joints, joints_dt):
        self.report = report
        self.scene = report["scene"]
        self.success = report["success"]
        self.criteria = report["criteria"]
        self.trajectory = trajectory
        self.joints = joints
        self.joints_dt = joints_dt

    def failed(self):
        """The names of the criteria that failed."""
        return [c["name"] for c in self.criteria if not c["passed"]]

    def __repr__(self):
        verdict = "success" if self.success else "failed: " + ", ".join(self.failed())
        return f"Simulation({self.scene}, {self.report['steps']} steps, {verdict})"


from ._arrays import TPSemiTiedHSMM  # noqa: E402
