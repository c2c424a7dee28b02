"""The package's DataError raised from Python code, with its code (docs/errors.md)."""

from ._taskc import DataError


def _data_error(code, message):
    """A ``DataError`` (also a ValueError) with ``.code`` and no diagnostics."""
    error = DataError(message)
    error.code = code
    error.diagnostics = []
    return error


def _count(name, value, optional=True):
    """``value`` as a whole number of at least 0 (None passes when optional), else a
    DataError E0603 naming the argument."""
    if value is None and optional:
        return None
    if isinstance(value, bool) or not hasattr(value, "__index__"):
        raise _data_error("E0603", f"{name} must be a whole number, not {value!r}")
    number = value.__index__()
    if number < 0:
        raise _data_error("E0603", f"{name} is {number}, but must be at least 0")
    return number


def _frame_key(frame):
    """A frame named or numbered from 0, else a DataError E0602."""
    if isinstance(frame, str):
        return frame
    if isinstance(frame, bool) or not hasattr(frame, "__index__") or frame.__index__() < 0:
        raise _data_error("E0602", f"a frame is given by its name or its number from 0, not {frame!r}")
    return frame.__index__()
