"""What a research file holds, told apart by content: a ``.npy`` array, an ``.npz``
archive, a ``torch.save`` archive, a joblib container or a pickle, each read without
running what it carries (``safe_load``, ``torch_zip``, and joblib's reading restricted
in ``_joblib``)."""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any

from motionconv.plugin_api import ReadError

from . import safe_load, torch_zip
from .safe_load import NPY_MAGIC, ZIP_MAGIC

JOBLIB_COMPRESSED = (b"ZF", b"\x78", b"\x1f\x8b", b"BZ", b"\xfd7zXZ", b"\x5d\x00")


def is_joblib(head: bytes) -> bool:
    """Whether a file's first bytes are joblib's: its array wrapper named in a pickle, or
    one of the compressors joblib.dump writes with (zlib, gzip, bz2, xz, lzma)."""
    return b"joblib.numpy_pickle" in head[:4096] or head.startswith(JOBLIB_COMPRESSED)


def load_joblib(path: Path) -> Any:
    """A ``joblib.dump`` file (WHAM's and 4D-Humans' outputs), through joblib's own array
    reading with the same restrictions: its array wrapper is the one class allowed beyond
    ``ALLOWED``, and an array of objects is read by the restricted unpickler."""
    from ._joblib import load  # an ImportError here names the extra (FormatSpec.extra)

    return load(path)


def load_zip(path: Path) -> Any:
    """An ``.npz`` archive's arrays, or what a ``torch.save`` archive holds."""
    try:
        archive = zipfile.ZipFile(path)
    except Exception as exc:  # noqa: BLE001 (BadZipFile, an unsupported zip version ...)
        raise ReadError(path, f"not a readable .npz archive (truncated?): {exc}") from None
    with archive:
        if torch_zip.is_torch_zip(archive.namelist()):
            return torch_zip.load_pt(path, archive)
        return safe_load.load_npz(path, archive)


def load_any(path: Path) -> Any:
    """What a ``.npy``, ``.npz`` or pickle file holds, told apart by content; all of it
    read under the memory cap (``safe_load.guarded``)."""
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise ReadError(path, f"cannot read it: {exc}") from None
    return safe_load.guarded(path, "file", lambda: _load(path, size))


def _load(path: Path, size: int) -> Any:
    with open(path, "rb") as fh:
        head = fh.read(4096)
        fh.seek(0)
        if head.startswith(ZIP_MAGIC):
            return load_zip(path)
        if head.startswith(NPY_MAGIC):
            return safe_load.load_npy(fh, path, size)
        if is_joblib(head):
            return load_joblib(path)
        if head[:1] == b"\x80" or head[:1] in (b"(", b"}", b"]"):
            return safe_load.unpickle(fh, path)
    raise ReadError(path, "not a .npy, .npz or pickle file")
