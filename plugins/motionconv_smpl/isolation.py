"""Every research read runs in a child process (``plugin_api.read_isolated``): the file
is a pickle, or may hold one, and came from the internet. The child has the memory cap
and a timeout over the whole read, both growing with the files it reads; the caller's
process keeps its own limits, and never unpickles the file's bytes."""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from motionconv.plugin_api import Motion, read_isolated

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
