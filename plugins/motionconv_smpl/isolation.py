"""Every research read runs in a child process (``plugin_api.read_isolated``): the file
is a pickle, or may hold one, and came from the internet. The child has the memory cap
and a timeout over the whole read, both growing with the files it reads; the caller's
process keeps its own limits, and never unpickles the file's bytes."""

from __future__ import annotations

import contextlib
import importlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from motionconv.plugin_api import ModelError, Motion, ReadError, read_isolated

SECONDS = 15.0  # a read of a small file this long is a hang
SECONDS_PER_BYTE = 1 / 10e6  # and one more second for each 10 MB it reads
MEMORY = 2 << 30  # bytes beyond the child's start, and 40 times what it reads
# modules the readers import on first use (np.median imports numpy.ma): imported here
# once, so that each child does not import them again
PRELOAD = ("numpy.ma",)
CRASHED = "reading it crashed or ran out of time or memory (a damaged or hostile file?)"


def size_of(*paths: Path | str | None) -> int:
    """The bytes of the files that exist among ``paths``."""
    total = 0
    for path in paths:
        if path is not None and Path(path).is_file():
            total += Path(path).stat().st_size
    return total


def read_in_child(reader: str, path: Path, options: dict[str, Any], *also: str | None) -> Motion:
    """``reader(path, **options)`` (a ``module:function``) in a child process, its limits
    from the size of ``path`` and of the other files it reads (``also``)."""
    for module in PRELOAD:
        importlib.import_module(module)
    size = size_of(path, *also)
    return read_isolated(
        reader,
        path,
        options,
        crashed=CRASHED,
        seconds=SECONDS + size * SECONDS_PER_BYTE,
        memory=MEMORY + 40 * size,
    )


@contextlib.contextmanager
def damage_is_a_read_error(path: Path, what: str) -> Iterator[None]:
    """Inside, any failure but our own errors is one ReadError naming the file: the data
    read is not laid out as ``what`` is (a key missing, a value of the wrong type), which
    in a file from the internet is damage, not a bug to show as a traceback."""
    try:
        yield
    except (ReadError, ModelError, ImportError, MemoryError, RecursionError):
        raise
    except Exception as exc:  # noqa: BLE001 (see the docstring)
        text = " ".join(str(exc).split())[:120]
        raise ReadError(
            path, f"not laid out as {what} (damaged?): {type(exc).__name__}: {text}"
        ) from None
