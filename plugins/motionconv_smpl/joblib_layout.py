"""joblib's layout read without joblib: ``joblib.dump`` writes a pickle in which each
numpy array is a ``NumpyArrayWrapper`` (its shape, dtype and order as BUILD state)
followed in the stream by the array's raw bytes, or, for an array of objects, by a
further pickle of it. Here the wrapper is a ``Pending`` of ours: its BUILD reads those
bytes (or that pickle, through the same allow-list machine), so no joblib version's
unpickler is ever reached. The file may be compressed as joblib compresses (zlib, gzip,
bz2, xz, lzma, and lz4 where installed): inflated with a limit, never past the budget.
"""

from __future__ import annotations

import bz2
import lzma
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from motionconv.plugin_api import (
    PICKLE_GLOBALS,
    Allowed,
    Pending,
    PickleBudget,
    PickleRefused,
    ReadError,
    is_plain_dtype,
)

NDARRAY = PICKLE_GLOBALS[("numpy", "ndarray")]
COMPRESSORS = (
    (b"\x78", "zlib"),
    (b"\x1f\x8b", "gzip"),
    (b"BZ", "bz2"),
    (b"\xfd7zXZ", "xz"),
    (b"\x5d\x00", "lzma"),
    (b"\x04\x22\x4d\x18", "lz4"),
)
OLD_JOBLIB = b"ZF"  # joblib before 0.10: arrays in files beside the pickle


class PendingWrapper(Pending):
    """A ``NumpyArrayWrapper``: BUILD gives its state, and the array follows it."""

    def build(self, state: Any, machine: Any) -> np.ndarray:
        if not isinstance(state, dict):
            raise PickleRefused("a joblib array whose state is not a dict")
        dtype, order = state.get("dtype"), state.get("order", "C")
        shape = state.get("shape")
        if state.get("subclass", NDARRAY) is not NDARRAY:
            raise PickleRefused("a joblib array of a subclass (only numpy.ndarray is read)")
        if not isinstance(dtype, np.dtype) or order not in ("C", "F"):
            raise PickleRefused("a joblib array without a dtype and an order")
        if not (isinstance(shape, tuple) and all(type(n) is int and n >= 0 for n in shape)):
            raise PickleRefused(f"a joblib array of shape {shape!r:.40}")
        if dtype.hasobject:
            return _objects(machine, dtype)
        if not is_plain_dtype(dtype):
            raise PickleRefused(f"a joblib array of dtype {dtype} (only plain dtypes)")
        if state.get("numpy_array_alignment_bytes") is not None:
            machine.take(machine.take(1)[0])  # one byte of padding length, the padding
        count = 1
        for n in shape:
            count *= n
        raw = machine.take(count * dtype.itemsize)
        flat = np.frombuffer(raw, dtype=dtype, count=count) if count else np.zeros(0, dtype)
        array = flat.reshape(shape[::-1]).T if order == "F" else flat.reshape(shape)
        array = array.copy()
        return array if array.dtype.isnative else array.astype(array.dtype.newbyteorder("="))


def _objects(machine: Any, dtype: np.dtype) -> np.ndarray:
    """An array of objects: a further pickle in the stream, read by the same machine."""
    if dtype != np.dtype(object):
        raise PickleRefused(f"a joblib array of records holding objects ({dtype})")
    value = machine.nested()
    if not (isinstance(value, np.ndarray) and value.dtype == np.dtype(object)):
        raise PickleRefused("a joblib array of objects that is not an array")
    return value


def _reconstructor(cls: Any, base: Any = None, state: Any = None) -> PendingWrapper:
    """``copyreg._reconstructor``: how protocols 0 and 1 make a class's instance; only
    joblib's wrapper is made."""
    if cls is not WRAPPER or state is not None:
        raise PickleRefused(f"refused to unpickle an instance of {cls!r:.60}")
    return PendingWrapper()


WRAPPER = Allowed("NumpyArrayWrapper", newobj=lambda *args: PendingWrapper())
GLOBALS: dict[tuple[str, str], Allowed] = {
    **PICKLE_GLOBALS,
    ("joblib.numpy_pickle", "NumpyArrayWrapper"): WRAPPER,
    ("copyreg", "_reconstructor"): Allowed("copyreg._reconstructor", _reconstructor),
    ("builtins", "object"): Allowed("object"),
}


def compressor(head: bytes) -> str | None:
    """The compressor joblib wrote a file with, by its first bytes (None: a plain pickle)."""
    return next((name for magic, name in COMPRESSORS if head.startswith(magic)), None)


def _decompressor(name: str, path: Path) -> Any:
    if name in ("zlib", "gzip"):
        return zlib.decompressobj(zlib.MAX_WBITS | (16 if name == "gzip" else 0))
    if name == "bz2":
        return bz2.BZ2Decompressor()
    if name in ("xz", "lzma"):
        return lzma.LZMADecompressor()
    try:
        from lz4.frame import LZ4FrameDecompressor
    except ImportError:
        raise ReadError(
            path, "a joblib file compressed with lz4: pip install lz4 to read it"
        ) from None
    return LZ4FrameDecompressor()


def inflate(data: bytes, path: Path, budget: PickleBudget) -> bytes:
    """A joblib file's pickle: ``data`` itself, or inflated as its first bytes say, with
    no more output than the budget allows (a small file cannot inflate to gigabytes)."""
    if data.startswith(OLD_JOBLIB):
        raise ReadError(
            path, "a joblib file from before joblib 0.10 (its arrays in files beside it)"
        )
    name = compressor(data)
    if name is None:
        return data
    limit = budget.inflated
    try:
        out = _decompressor(name, path).decompress(data, limit + 1)
    except ReadError:
        raise
    except Exception as exc:  # noqa: BLE001 (zlib.error, OSError, LZMAError, lz4's ...)
        raise ReadError(path, f"its {name} stream is damaged: {exc}") from None
    budget.take_bytes(len(out), f"its {name} stream")
    return out
