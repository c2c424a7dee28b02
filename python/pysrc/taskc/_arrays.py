"""The array route: a task-parameterized semi-tied HSMM fitted to NumPy arrays, without a
task file. The settings are written as a task file in a temporary folder, next to the
demonstrations as CSV, and compiled by the same checker, so they are validated with the
task file's own codes and messages."""

import pathlib
import re
import tempfile

import numpy as _np

from ._taskc import TaskError, frame_columns
from ._errors import _data_error


# What the task file is written from: names (blocks, frames, keys) and words (an option's
# name, or a number with its unit, such as `100 steps`). Anything else could change the
# file's structure rather than give a value, and is refused before it is written.
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_WORD = re.compile(r"[A-Za-z0-9_.+\- ]+\Z")


def _name(what, name):
    if not isinstance(name, str) or not _NAME.match(name):
        raise _data_error("E0603", f"{what} {name!r} is not a name: letters, digits and _, not starting with a digit")
    return name


def _value(v, key="a setting"):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, _np.integer)):
        return str(int(v))
    if isinstance(v, (float, _np.floating)):
        return repr(float(v))
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x, key) for x in v) + "]"
    if isinstance(v, str) and _WORD.match(v):
        return v
    raise _data_error(
        "E0603",
        f"{key} = {v!r}: a setting is a number, true or false, a list, or a word such as "
        "`left_right` or `100 steps`",
    )


def _section(name, settings):
    if not settings:
        return ""
    if not isinstance(settings, dict):
        raise _data_error("E0603", f"{name} is a dict of its keys, not {settings!r}")
    inner = ", ".join(f"{_name(f'a key of {name}', key)} = {_value(value, key)}" for key, value in settings.items())
    return f"  {name} {{ {inner} }}\n"


class TPSemiTiedHSMM:
    """A TP semi-tied HSMM in the style of scikit-learn.

    ``layout``: the state's blocks as (name, space) with space an int n (R^n) or "quat";
    default one block ``x`` of the demonstrations' width. ``frames``: name -> kind
    (``pose``, ``pose2``, ``affine``); default a single identity frame. The other keywords
    are the task file's model settings (``em``, ``semi_tied``, ``hsmm`` as dicts of their
    keys, e.g. ``hsmm={"d_max": "100 steps"}``) and ``controller`` its controller's.
    """

    def __init__(self, k, alpha=1.0, *, dt=0.1, layout=None, frames=None, derivatives=1,
                 init=None, temporal=None, topology=None, cov_reg=None, seed=None,
                 spread=None, em=None, semi_tied=None, hsmm=None, controller=None):
        self.k = k
        self.alpha = alpha
        self.dt = dt
        self.layout = layout
        if frames is not None and not isinstance(frames, dict):
            raise _data_error("E0603", f"frames is a dict of name -> kind (pose, pose2, affine), not {frames!r}")
        self.frames = dict(frames or {})
        self.derivatives = derivatives
        self.init = init
        self.temporal = temporal
        self.topology = topology
        self.cov_reg = cov_reg
        self.seed = seed
        self.spread = spread
        self.em = em
        self.semi_tied = semi_tied
        self.hsmm = hsmm
        self.controller = controller

    def _blocks(self, width):
        if self.layout is None:
            return [("x", width)]
        blocks = []
        for block in self.layout:
            if not isinstance(block, (tuple, list)) or len(block) != 2:
                raise _data_error("E0603", f"a layout block is (name, space), not {block!r}")
            name, space = block
            if space != "quat" and (isinstance(space, bool) or not isinstance(space, (int, _np.integer)) or space < 1):
                raise _data_error("E0603", f"block `{name}`: its space is a dimension (1, 2, 3, ...) or \"quat\", not {space!r}")
            blocks.append((_name("a block's name", name), 4 if space == "quat" else int(space)))
        return blocks

    def _source(self, blocks, rates, varying):
        spaces = {name: ("quat" if (dict(self.layout or []).get(name) == "quat") else f"R{dim}") for name, dim in blocks}
        lines = ["task arrays", f"dt = {_value(self.dt, 'dt')} s", f"derivatives = {_value(self.derivatives, 'derivatives')}", "state {"]
        lines += [f"  {name} = {spaces[name]}" for name, _ in blocks]
        lines.append("}")
        if self.frames:
            for name, kind in self.frames.items():
                extra = ", varying = true" if name in varying else ""
                lines.append(f"frame {_name('a frame', name)} {{ kind = {_name('a frame kind', kind)}, from = columns{extra} }}")
        else:
            lines.append("frame world { from = identity }")
        columns = ", ".join(f"{name} = [{', '.join(f'{name}_{i + 1}' for i in range(dim))}]" for name, dim in blocks)
        lines += ["demos {", '  files = "demo_*.csv"', f"  columns {{ {columns} }}"]
        if rates:
            rate_columns = ", ".join(
                f"{name} = [{', '.join(f'{name}_{i + 1}_rate' for i in range(dim))}]" for name, dim in blocks
            )
            lines.append(f"  rate_columns {{ {rate_columns} }}")
        lines += ["}", "model {", f"  k = {_value(self.k, 'k')}", f"  alpha = {_value(self.alpha, 'alpha')}"]
        for key in ("init", "seed", "cov_reg", "spread", "topology", "temporal"):
            value = getattr(self, key)
            if value is not None:
                lines.append(f"  {key} = {_value(value, key)}")
        source = "\n".join(lines) + "\n"
        source += _section("em", self.em) + _section("semi_tied", self.semi_tied) + _section("hsmm", self.hsmm)
        source += "}\n"
        if self.controller:
            if not isinstance(self.controller, dict):
                raise _data_error("E0603", f"controller is a dict of its keys, not {self.controller!r}")
            source += "controller {\n" + "".join(
                f"  {_name('a key of controller', key)} = {_value(v, key)}\n" for key, v in self.controller.items()
            ) + "}\n"
        return source

    def fit(self, demos, frames=None):
        """Fits the model to ``demos`` (a list of T_i x n arrays of the state's values, or
        T_i x 2n with their rates after them) seen from ``frames`` (a list, one dict per
        demonstration, name -> frame as ``Model.reproduce`` takes them). Returns self."""
        self.task_ = self._task_of(demos, frames)
        self.model_ = self.task_.train()
        return self

    def score(self, demos, frames=None):
        """The mean log-likelihood per datapoint of ``demos`` seen from ``frames`` (as
        ``fit`` takes them) under the fitted model: of the mixture (``temporal="none"``),
        the HMM's forward pass, or the HSMM's explicit-duration forward pass."""
        self._fitted()
        task = self._task_of(demos, frames)
        total, points = self.model_._native.log_likelihood_of(task._native)
        return total / points

    def _fitted(self):
        if not hasattr(self, "model_"):
            raise _data_error("E0603", "this TPSemiTiedHSMM is not fitted yet: call fit(demos, frames) first")

    def _task_of(self, demos, frames):
        """The demonstrations written as CSV files beside a task file of these settings, in
        a temporary folder, and compiled: a TaskError carries the checker's diagnostics."""
        from . import Task, _frame_values

        for name, kind in self.frames.items():
            _name("a frame", name)
            if not isinstance(kind, str) or frame_columns(kind, name, 0) is None:
                raise _data_error("E0603", f"frame `{name}`: its kind is pose, pose2 or affine, not {kind!r}")
        if isinstance(self.dt, (bool, str)) or not isinstance(self.dt, (int, float, _np.number)):
            raise _data_error("E0603", f"dt is a number of seconds, not {self.dt!r}")
        try:
            demos = [_np.asarray(d, dtype=float) for d in demos]
        except (TypeError, ValueError):
            raise _data_error("E0601", "each demonstration is a 2-D array of numbers (steps x values)") from None
        if any(d.ndim != 2 for d in demos):
            shapes = ", ".join(str(d.shape) for d in demos if d.ndim != 2)
            raise _data_error("E0601", f"each demonstration is a 2-D array (steps x values), not of shape {shapes}")
        if not demos:
            raise _data_error("E0201", "no demonstrations: give at least one array")
        widths = {d.shape[1] for d in demos}
        if len(widths) != 1 or any(d.ndim != 2 for d in demos):
            raise _data_error("E0601", f"the demonstrations have {sorted(widths)} columns; they must be 2-D arrays with the same number")
        width = widths.pop()
        blocks = self._blocks(width)
        n = sum(dim for _, dim in blocks)
        if width not in (n, 2 * n):
            raise _data_error("E0601", f"the demonstrations have {width} columns; the layout has {n} values ({2 * n} with rates)")
        rates = width == 2 * n
        frames = frames if frames is not None else [{} for _ in demos]
        if len(frames) != len(demos):
            raise _data_error("E0602", f"{len(frames)} frame sets for {len(demos)} demonstrations")
        varying = {
            name for per_demo in frames for name, value in per_demo.items()
            if any(_np.ndim(part) == 2 for part in value)
        }
        header = [f"{name}_{i + 1}" for name, dim in blocks for i in range(dim)]
        if rates:
            header += [f"{name}_{i + 1}_rate" for name, dim in blocks for i in range(dim)]
        with tempfile.TemporaryDirectory(prefix="taskc-") as folder:
            folder = pathlib.Path(folder)
            for number, (demo, per_demo) in enumerate(zip(demos, frames), start=1):
                table = self._demo_table(number, demo, per_demo, blocks, _frame_values)
                _np.savetxt(folder / f"demo_{number}.csv", table[1], delimiter=",",
                            header=",".join(header + table[0]), comments="", fmt="%.17g")
            path = folder / "arrays.task"
            path.write_text(self._source(blocks, rates, varying))
            try:
                return Task.load(path)
            except TaskError as error:
                messages = "; ".join(
                    f"[{d.code}] {d.message}" + (f" ({d.help})" if d.help else "") for d in error.diagnostics
                )
                error.args = (messages or str(error),)
                raise

    def _demo_table(self, number, demo, per_demo, blocks, frame_values):
        """Demonstration ``number``'s frame columns and its whole table (values, rates,
        frames), each frame repeated over the steps when it is constant."""
        unknown = set(per_demo) - set(self.frames)
        if unknown:
            raise _data_error("E0602", f"demonstration {number}: no frame named {', '.join(sorted(unknown))}; "
                              f"the frames are {', '.join(self.frames) or 'none'}")
        missing = set(self.frames) - set(per_demo)
        if missing:
            raise _data_error("E0602", f"demonstration {number}: the frames {', '.join(sorted(missing))} are missing")
        euclidean = sum(dim for name, dim in blocks if dict(self.layout or []).get(name) != "quat")
        columns, blocks_of_values = [], [demo]
        for name, kind in self.frames.items():
            names = frame_columns(kind, name, euclidean)
            values = frame_values(name, kind, names, per_demo[name])
            if values.shape[0] == 1:
                values = _np.repeat(values, demo.shape[0], axis=0)
            if values.shape[0] != demo.shape[0]:
                raise _data_error(
                    "E0601",
                    f"demonstration {number}: frame `{name}` has {values.shape[0]} steps, the demonstration {demo.shape[0]}",
                )
            columns += names
            blocks_of_values.append(values)
        return columns, _np.concatenate(blocks_of_values, axis=1)

    def reproduce(self, frames=None, start=None, horizon=None, solver=None):
        """Reproduces the fitted skill in ``frames`` (name -> frame) from ``start``."""
        self._fitted()
        if not self.frames:
            frames = frames or {}
        return self.model_.reproduce(frames=frames, start=start, horizon=horizon, solver=solver)
