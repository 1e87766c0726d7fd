"""The library API: read, write, convert, formats."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .errors import ModelError, MotionConvError, ReadError, WriteError, warn
from .fileio import atomic_output, check_output
from .losses import losses
from .model import Motion
from .plugins import registry
from .registry import FormatSpec


def formats() -> list[FormatSpec]:
    """Every registered format, sorted by name."""
    return registry().all()


def read(path: os.PathLike | str, format: str | None = None, **options: Any) -> Motion:
    """Read a motion file into the neutral model (metres, +Y up)."""
    path = Path(path)
    if not path.exists():
        raise ReadError(path, "no such file")
    if path.is_dir():
        raise ReadError(path, "is a folder, not a file")
    spec = registry().for_reading(path, format)
    opts = spec.check_options(options, "read")
    try:
        motion = spec.load_reader()(path, **opts)
    except ModelError as exc:  # a reader's arrays the model refuses: name the file
        raise ReadError(path, f"does not make a valid motion: {exc}") from exc
    except MotionConvError:
        raise
    except ImportError as exc:  # an optional library this format needs
        raise spec.missing_library(path, exc) from exc
    except (OSError, UnicodeError, EOFError) as exc:
        raise ReadError(path, f"cannot read: {exc}") from exc
    motion.meta.setdefault("source_format", spec.name)
    motion.meta.setdefault("source_path", str(path))
    return motion


def write(
    motion: Motion,
    path: os.PathLike | str,
    format: str | None = None,
    *,
    force: bool = False,
    inputs: tuple[os.PathLike | str, ...] = (),
    **options: Any,
) -> Path:
    """Write a motion atomically. Like ``convert`` (and the command line), an existing file
    is kept unless ``force=True``."""
    path = Path(path)
    spec = registry().for_writing(path, format)
    opts = spec.check_options(options, "write")
    check_output(path, force=force, inputs=tuple(Path(p) for p in inputs))
    lost = losses(motion, spec.cannot_hold)
    if lost:
        warn(f"{spec.name} cannot hold {'; '.join(lost)}: not written", path)
    try:
        writer = spec.load_writer()
    except ImportError as exc:
        raise spec.missing_library(path, exc) from exc
    try:
        with atomic_output(path) as out:  # the one writer contract: writer(motion, out, ...)
            writer(motion, out, **opts)
    except ModelError as exc:  # the model refused what the writer derived: name the output
        raise WriteError(path, f"cannot be written: {exc}") from exc
    except MotionConvError:
        raise
    except ImportError as exc:
        raise spec.missing_library(path, exc) from exc
    except OSError as exc:
        raise WriteError(path, f"cannot write: {exc}") from exc
    return path


def convert(
    src: os.PathLike | str,
    dst: os.PathLike | str,
    *,
    from_format: str | None = None,
    to_format: str | None = None,
    read_options: dict[str, Any] | None = None,
    write_options: dict[str, Any] | None = None,
    force: bool = False,
) -> Motion:
    """Read ``src`` and write ``dst``; returns the motion that was written."""
    dst_path = Path(dst)
    # Fail on the output before reading a possibly long input.
    spec = registry().for_writing(dst_path, to_format)
    spec.check_options(write_options or {}, "write")
    check_output(dst_path, force=force, inputs=(Path(src),))
    motion = read(src, from_format, **(read_options or {}))
    write(motion, dst_path, spec.name, force=force, inputs=(Path(src),), **(write_options or {}))
    return motion
