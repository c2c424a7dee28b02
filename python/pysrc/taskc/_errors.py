"""The package's DataError raised from Python code, with its code (docs/errors.md)."""

from ._taskc import DataError


def _data_error(code, message):
    """A ``DataError`` (also a ValueError) with ``.code`` and no diagnostics."""
    error = DataError(message)
    error.code = code
    error.diagnostics = []
    return error
