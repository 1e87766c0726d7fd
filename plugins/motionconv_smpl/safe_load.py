"""``.npy`` and ``.npz`` files read without running what they carry.

An array of plain numbers or text is read straight from its bytes, its header's shape
checked against the bytes there are before anything is read or allocated. An array of
objects (``np.save`` of a dict, as MDM's ``results.npy``) is a pickle after its header:
that goes through the allow-list unpickler (``plugin_api.load_pickle``). An ``.npz``
member's size is checked against the file's budget before it is inflated.
"""

from __future__ import annotations

import io
import tokenize
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from motionconv.plugin_api import PickleBudget, ReadError, is_plain_dtype, load_pickle

from .joblib_layout import GLOBALS

NPY_MAGIC = b"\x93NUMPY"
ZIP_MAGIC = b"PK\x03\x04"
MOST_MEMBERS = 10_000  # an .npz of more arrays than this is damage, not a take


def _header(data: bytes, path: Path, where: str) -> tuple[tuple[int, ...], bool, np.dtype, int]:
    """(shape, fortran, dtype, offset of the data) from a ``.npy`` header."""
    stream = io.BytesIO(data)
    try:
        version = np.lib.format.read_magic(stream)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(stream)
        else:
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(stream)
    except (ValueError, OSError, SyntaxError, TypeError, tokenize.TokenError) as exc:
        raise ReadError(path, f"not a readable .npy array{where}: {exc}") from None
    return shape, fortran, dtype, stream.tell()


def load_npy(data: bytes, path: Path, budget: PickleBudget, member: str | None = None) -> Any:
    """What one ``.npy`` file's bytes hold (see the module's docstring)."""
    where = f" ({member})" if member else ""
    shape, fortran, dtype, start = _header(data, path, where)
    if dtype.hasobject:  # np.save of a dict (MDM's results.npy): a 0-d object array
        value = load_pickle(
            data, path, pos=start, globals=GLOBALS, budget=budget, what=f"the .npy pickle{where}"
        )
        if isinstance(value, np.ndarray) and value.dtype.hasobject and value.ndim == 0:
            return value.item()
        return value
    if not is_plain_dtype(dtype):
        raise ReadError(path, f"the .npy array{where} is of dtype {dtype}: not numbers or text")
    count = 1
    for n in shape:  # Python integers: a damaged shape's product cannot wrap round
        count *= int(n)
    need, available = count * dtype.itemsize, len(data) - start
    if available < need:
        raise ReadError(
            path,
            f"the .npy array{where} is cut short: {available} of {need} bytes for shape {shape}",
        )
    array = np.frombuffer(data, dtype=dtype, count=count, offset=start)
    return array.reshape(shape, order="F" if fortran else "C").copy()


def load_npz(path: Path, archive: zipfile.ZipFile, budget: PickleBudget) -> dict[str, Any]:
    """Every array of an open ``.npz`` archive, by name (without ``.npy``)."""
    members = [info for info in archive.infolist() if not info.is_dir()]
    if len(members) > MOST_MEMBERS:
        raise ReadError(path, f"an .npz of {len(members):,} members (at most {MOST_MEMBERS:,})")
    out: dict[str, Any] = {}
    for info in members:
        name = info.filename.removesuffix(".npy")
        data = read_member(path, archive, info, info.file_size, budget)
        out[name] = load_npy(data, path, budget, info.filename)
    return out


def read_member(
    path: Path, archive: zipfile.ZipFile, info: zipfile.ZipInfo, need: int, budget: PickleBudget
) -> bytes:
    """``need`` bytes of a zip member, its declared size checked against them and the
    budget before anything is inflated, and no more than that inflated."""
    if info.file_size < need:
        raise ReadError(path, f"{info.filename} holds {info.file_size} of {need} bytes")
    budget.take_bytes(need, f"the member {info.filename}")
    try:
        with archive.open(info) as member:
            data = member.read(need)
    except Exception as exc:  # noqa: BLE001 (a damaged member: CRC, zlib, a bad header)
        raise ReadError(path, f"the member {info.filename} cannot be read: {exc}") from None
    if len(data) < need:
        raise ReadError(path, f"{info.filename} is cut short: {len(data)} of {need} bytes")
    return data
