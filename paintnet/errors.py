"""paintnet's own error type: one line that names the file (and line) and the problem."""

from __future__ import annotations

from pathlib import Path


class PaintNetError(Exception):
    """Base class of every error paintnet raises on purpose."""


class InputError(PaintNetError, ValueError):
    """A bad input: a malformed file, a wrong unit, an empty mesh, NaNs, a missing split.

    ``str(err)`` is a single line ``path:line: message`` (line only when known), which the CLI
    prints before exiting non-zero.
    """

    def __init__(self, message: str, path: str | Path | None = None, line: int | None = None):
        self.message = " ".join(str(message).split())
        self.path = None if path is None else str(path)
        self.line = line
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = ""
        if self.path is not None:
            where = self.path if self.line is None else f"{self.path}:{self.line}"
            where += ": "
        return where + self.message
