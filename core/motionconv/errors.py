"""Errors and warnings: every failure a user can cause is a MotionConvError.

The CLI prints ``str(error)`` as one line and exits 1, so each message names the
file, where in it (line, frame or field) and what was expected.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import warnings
from collections.abc import Iterator

# Whether the command line is running: messages then name its flags (--force), else the
# library's keyword arguments (force=True).
_COMMAND_LINE: contextvars.ContextVar[bool] = contextvars.ContextVar("command_line", default=False)


def flag(command_line: str, library: str) -> str:
    """How to say an option in a message: the CLI flag, or the library's keyword."""
    return command_line if _COMMAND_LINE.get() else library


@contextlib.contextmanager
def command_line() -> Iterator[None]:
    """Within it, the current context is the command line (``run`` uses it)."""
    token = _COMMAND_LINE.set(True)
    try:
        yield
    finally:
        _COMMAND_LINE.reset(token)


class MotionConvError(Exception):
    """Base class of every error motionconv raises on purpose."""


class ModelError(MotionConvError, ValueError):
    """A Skeleton or Motion whose arrays are inconsistent or invalid."""


class OptionError(MotionConvError, ValueError):
    """An unknown reader/writer option or a value of the wrong type."""


class UnknownFormatError(MotionConvError):
    """No registered format matches a name, an extension or a file's content."""

    def __init__(self, message: str, known: list[str] | None = None) -> None:
        self.known = sorted(known or [])
        if self.known:
            message = f"{message} (known formats: {', '.join(self.known)})"
        super().__init__(message)


def _where(
    path: os.PathLike | str | None, line: int | None, frame: int | None, field: str | None
) -> str:
    parts = []
    if path is not None:
        parts.append(str(path))
    if line is not None:
        parts.append(f"line {line}")
    if frame is not None:
        parts.append(f"frame {frame}")
    if field is not None:
        parts.append(field)
    return ", ".join(parts)


class ReadError(MotionConvError):
    """A file that cannot be read: names the path and the line, frame or field."""

    def __init__(
        self,
        path: os.PathLike | str | None,
        message: str,
        *,
        line: int | None = None,
        frame: int | None = None,
        field: str | None = None,
    ) -> None:
        self.path = None if path is None else str(path)
        self.line, self.frame, self.field = line, frame, field
        self.detail = message
        where = _where(path, line, frame, field)
        super().__init__(f"{where}: {message}" if where else message)


class WriteError(MotionConvError):
    """An output that cannot be written (folder missing, would overwrite, format limit)."""

    def __init__(self, path: os.PathLike | str | None, message: str) -> None:
        self.path = None if path is None else str(path)
        self.detail = message
        super().__init__(f"{path}: {message}" if path is not None else message)


class MotionConvWarning(UserWarning):
    """Something a reader repaired, skipped or guessed; never silently."""


def warn(
    message: str,
    path: os.PathLike | str | None = None,
    *,
    line: int | None = None,
    frame: int | None = None,
) -> None:
    """Issue a MotionConvWarning naming the file (and line or frame) it concerns."""
    where = _where(path, line, frame, None)
    warnings.warn(MotionConvWarning(f"{where}: {message}" if where else message), stacklevel=2)
