"""motionconv: convert skeletal motion between formats through one neutral model.

>>> import motionconv
>>> motion = motionconv.read("capture.jsonl")      # doctest: +SKIP
>>> motionconv.write(motion, "capture.bvh")         # doctest: +SKIP
"""

from __future__ import annotations

from importlib import metadata

from .api import check_write, convert, formats, ground, read, retarget, write
from .errors import (
    ModelError,
    MotionConvError,
    MotionConvWarning,
    OptionError,
    ReadError,
    UnknownFormatError,
    WriteError,
)
from .io.hookspecs import hookimpl
from .io.registry import FormatSpec, Option
from .model import Motion, Skeleton, ops, rotations, sampling


def _version() -> str:
    """The installed distribution's version (pyproject.toml is its one source)."""
    try:
        return metadata.version("motionconv")
    except metadata.PackageNotFoundError:  # run from a source tree that is not installed
        return "0+unknown"


__version__ = _version()

__all__ = [
    "FormatSpec",
    "ModelError",
    "Motion",
    "MotionConvError",
    "MotionConvWarning",
    "Option",
    "OptionError",
    "ReadError",
    "Skeleton",
    "UnknownFormatError",
    "WriteError",
    "check_write",
    "convert",
    "formats",
    "ground",
    "hookimpl",
    "ops",
    "read",
    "retarget",
    "rotations",
    "sampling",
    "write",
]
