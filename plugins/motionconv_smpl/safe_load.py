"""Loading ``.npy``, ``.npz`` and ``.pkl`` files without running what they carry.

A pickle is a program: loading one with ``pickle.load`` or ``np.load(allow_pickle=True)``
runs whatever it names. Research files are pickles often (AIST++'s ``.pkl``, MDM's
``results.npy``, a ``.npy`` of a dict), so every pickle here goes through a restricted
unpickler that builds only numpy arrays, dtypes and scalars, dicts, lists, tuples, sets,
strings, bytes and numbers. Anything else it is asked to build (a class, a function) is a
ReadError naming it, and nothing runs. Arrays without objects load through numpy with
pickles refused.
"""

from __future__ import annotations

import io
import pickle
import tokenize
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from motionconv.plugin_api import ReadError, memory_cap

# (module, name) a pickle may ask for: what numpy needs to rebuild an array, a dtype and
# a scalar, under the module names numpy 1 and 2 pickle them with
ALLOWED = frozenset(
    (module, name)
    for core in ("numpy.core", "numpy._core")
    for module, name in (
        (f"{core}.multiarray", "_reconstruct"),
        (f"{core}.multiarray", "scalar"),
        (f"{core}.numeric", "_frombuffer"),
    )
) | {("numpy", "ndarray"), ("numpy", "dtype")}
# containers whose joblib, torch or chumpy objects need their own library to read
NEEDS = {
    "joblib": "a joblib container (WHAM's and 4D-Humans' .pkl)",
    "torch": "a PyTorch container (.pt, GVHMR's results)",
    "chumpy": "a chumpy model (the original SMPL .pkl; use its .npz)",
}
NPY_MAGIC = b"\x93NUMPY"
ZIP_MAGIC = b"PK\x03\x04"


class _Restricted(pickle.Unpickler):
    def __init__(self, stream: BinaryIO, path: Path) -> None:
        super().__init__(stream, encoding="latin1")
        self._path = path

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in ALLOWED:
            return super().find_class(module, name)
        if module == "builtins" and name in ("set", "frozenset", "complex", "bytearray"):
            return super().find_class(module, name)
        library = module.split(".")[0]
        why = f": {NEEDS[library]}" if library in NEEDS else ""
        raise ReadError(
            self._path,
            f"refused to unpickle {module}.{name} (a pickle may only hold arrays, dicts, "
            f"lists, strings and numbers here; loading it would run its code){why}",
        )


def memory_allowance(path: Path) -> int:
    """How much memory (bytes) reading ``path`` may take: 2 GB and 40 times the file (a
    damaged length field then fails fast as an allocation, not after minutes of paging)."""
    try:
        size = path.stat().st_size
    except OSError:
        size = 0
    return (2 << 30) + 40 * size


def guarded(path: Path, what: str, load: Callable[[], Any]) -> Any:
    """``load()`` under the memory cap (``memory_allowance``), every failure but our own
    ReadError one ReadError naming ``what`` the file was read as: only allowed objects
    are built, so any failure is damage."""
    try:
        with memory_cap(memory_allowance(path)):
            return load()
    except (ReadError, ImportError):  # an ImportError names the extra a container needs
        raise
    except MemoryError:
        raise ReadError(path, f"{what} claims more memory than there is (damaged?)") from None
    except Exception as exc:  # noqa: BLE001 (see the docstring)
        raise ReadError(
            path, f"not a readable {what} (truncated or damaged?): {type(exc).__name__}: {exc}"
        ) from None


def unpickle(stream: BinaryIO, path: Path) -> Any:
    """One pickle from ``stream``, restricted (see the module's docstring)."""
    return guarded(path, "pickle", _Restricted(stream, path).load)


def load_npy(stream: BinaryIO, path: Path, available: int, member: str | None = None) -> Any:
    """One ``.npy`` array from ``stream``: through numpy when it holds no objects, through
    the restricted unpickler when it does (a pickled dict saved with ``np.save``). Its
    header's shape is checked against the ``available`` bytes before anything is read or
    allocated, so a damaged shape cannot claim more memory than the file holds."""
    where = f" ({member})" if member else ""
    try:
        version = np.lib.format.read_magic(stream)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(stream)
        else:
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(stream)
    except (ValueError, OSError, SyntaxError, TypeError, tokenize.TokenError) as exc:
        raise ReadError(path, f"not a readable .npy array{where}: {exc}") from None
    if dtype.hasobject:  # np.save of a dict (MDM's results.npy): a 0-d object array
        value = unpickle(stream, path)
        if isinstance(value, np.ndarray) and value.dtype.hasobject and value.ndim == 0:
            return value.item()
        return value
    count = 1
    for n in shape:  # Python integers: a damaged shape's product cannot wrap round
        count *= int(n)
    need = count * dtype.itemsize
    data = stream.read(need) if need <= available else b""
    if len(data) < need:
        raise ReadError(
            path,
            f"the .npy array{where} is cut short: {min(available, need)} of {need} bytes "
            f"for shape {shape}",
        )
    array = np.frombuffer(data, dtype=dtype, count=count)
    return array.reshape(shape, order="F" if fortran else "C").copy()


def load_npz(path: Path, archive: zipfile.ZipFile) -> dict[str, Any]:
    """Every array of an open ``.npz`` archive, by name (without ``.npy``)."""
    out: dict[str, Any] = {}
    for info in archive.infolist():
        if info.is_dir():
            continue
        name = info.filename.removesuffix(".npy")
        try:
            with archive.open(info) as member:
                stream = io.BufferedReader(member)
                out[name] = load_npy(stream, path, info.file_size, info.filename)
        except ReadError:
            raise
        except Exception as exc:  # noqa: BLE001 (a damaged member: CRC, zlib, short)
            raise ReadError(
                path, f"the .npz member {info.filename} cannot be read: {exc}"
            ) from None
    return out
