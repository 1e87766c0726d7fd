"""What a research file holds, told apart by content: a ``.npy`` array, an ``.npz``
archive, a ``torch.save`` archive, or a pickle (joblib's too, compressed or not), each
read without running what it carries (``safe_load``, ``torch_zip``, ``joblib_layout``,
all through the allow-list unpickler) under one budget for the file."""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any

from motionconv.plugin_api import PickleBudget, PickleRefused, ReadError, load_pickle

from . import joblib_layout, safe_load, torch_zip
from .safe_load import NPY_MAGIC, ZIP_MAGIC

PICKLE_STARTS = (b"\x80", b"(", b"}", b"]")  # a protocol 2+ pickle, or 0 and 1's dicts and lists


def load_zip(path: Path, budget: PickleBudget) -> Any:
    """An ``.npz`` archive's arrays, or what a ``torch.save`` archive holds."""
    try:
        archive = zipfile.ZipFile(path)
    except Exception as exc:  # noqa: BLE001 (BadZipFile, an unsupported zip version ...)
        raise ReadError(path, f"not a readable .npz archive (truncated?): {exc}") from None
    with archive:
        if torch_zip.is_torch_zip(archive.namelist()):
            return torch_zip.load_pt(path, archive, budget)
        return safe_load.load_npz(path, archive, budget)


def load_any(path: Path, budget: PickleBudget | None = None) -> Any:
    """What a ``.npy``, ``.npz``, ``.pt`` or pickle file holds, told apart by content."""
    budget = budget or PickleBudget()
    try:
        return _load(path, budget)
    except PickleRefused as exc:  # a budget spent outside a pickle (a member's size)
        raise ReadError(path, str(exc)) from None
    except OSError as exc:
        raise ReadError(path, f"cannot read it: {exc}") from None
    except (IndexError, KeyError, ValueError, TypeError, EOFError) as exc:  # zipfile's own
        raise ReadError(path, f"a damaged container: {type(exc).__name__}: {exc}") from None


def _load(path: Path, budget: PickleBudget) -> Any:
    with open(path, "rb") as fh:
        head = fh.read(8)
    if head.startswith(ZIP_MAGIC):
        return load_zip(path, budget)
    data = path.read_bytes()
    if head.startswith(NPY_MAGIC):
        return safe_load.load_npy(data, path, budget)
    data = joblib_layout.inflate(data, path, budget)
    if data[:1] in PICKLE_STARTS:
        return load_pickle(data, path, globals=joblib_layout.GLOBALS, budget=budget)
    raise ReadError(path, "not a .npy, .npz or pickle file")
