"""PyTorch's ``torch.save`` files (GVHMR's ``hmr4d_results.pt``) read without PyTorch and
without running what they carry.

Such a file is a zip: ``<name>/data.pkl`` pickles the saved object, each tensor as a call
of ``torch._utils._rebuild_tensor_v2`` on a storage named by a persistent id
(``("storage", torch.FloatStorage, key, location, count)``) whose bytes are the member
``<name>/data/<key>``. The allow-list machine here knows those names, the typed storages
of plain numbers and ``collections.OrderedDict``; anything else is refused by name. A
storage's member is checked against the size it must hold before it is inflated, and
every tensor against its storage (its last element, 0-d tensors too).
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from motionconv.plugin_api import (
    PICKLE_GLOBALS,
    Allowed,
    PickleBudget,
    PickleRefused,
    load_pickle,
)

from .safe_load import read_member

# torch's typed storages of plain numbers, as torch.save names them, and their numpy types
STORAGES = {
    "DoubleStorage": np.float64,
    "FloatStorage": np.float32,
    "HalfStorage": np.float16,
    "LongStorage": np.int64,
    "IntStorage": np.int32,
    "ShortStorage": np.int16,
    "CharStorage": np.int8,
    "ByteStorage": np.uint8,
    "BoolStorage": np.bool_,
}
MARKERS = {Allowed(f"torch.{name}"): np.dtype(t) for name, t in STORAGES.items()}
LARGEST_VIEW = 64 << 20  # bytes a tensor may take beyond its storage's (stride-0 views)


def is_torch_zip(names: list[str]) -> bool:
    """Whether a zip's member names are a torch.save archive's."""
    return any(n.endswith("/data.pkl") for n in names)


def _ints(value: Any, what: str) -> tuple[int, ...]:
    if not (isinstance(value, tuple) and all(type(n) is int and n >= 0 for n in value)):
        raise PickleRefused(f"a tensor {what} of {value!r:.40}")
    return value


def _rebuild(storage: Any, offset: Any, size: Any, stride: Any, *_rest: Any) -> np.ndarray:
    """A tensor as a numpy array: ``size`` elements of ``storage`` from ``offset`` on,
    ``stride`` elements apart along each axis; refused unless every element it reaches
    (offset + (size - 1) . stride, a 0-d tensor's offset too) lies in the storage."""
    if not isinstance(storage, np.ndarray) or storage.ndim != 1:
        raise PickleRefused("a tensor without its storage")
    size, stride = _ints(size, "size"), _ints(stride, "stride")
    if type(offset) is not int or offset < 0 or len(size) != len(stride):
        raise PickleRefused("a tensor whose offset, size and stride do not fit")
    count = 1
    for n in size:
        count *= n
    if count == 0:
        return np.zeros(size, dtype=storage.dtype)
    last = offset + sum((n - 1) * s for n, s in zip(size, stride))
    if last >= len(storage):
        raise PickleRefused(
            f"a tensor reaching element {last} of a storage of {len(storage)} (offset {offset})"
        )
    if count > len(storage) and count * storage.itemsize > LARGEST_VIEW:
        raise PickleRefused(f"a tensor of {count:,} elements on a storage of {len(storage):,}")
    item = storage.itemsize
    view = np.lib.stride_tricks.as_strided(
        storage[offset:], shape=size, strides=tuple(s * item for s in stride), writeable=False
    )
    return np.array(view)


def _parameter(data: Any, *_rest: Any) -> Any:
    """``torch._utils._rebuild_parameter``: an nn.Parameter is its tensor."""
    if not isinstance(data, np.ndarray):
        raise PickleRefused("a parameter without its tensor")
    return data


GLOBALS: dict[tuple[str, str], Allowed] = {
    **PICKLE_GLOBALS,
    ("torch._utils", "_rebuild_tensor_v2"): Allowed("_rebuild_tensor_v2", _rebuild),
    ("torch._utils", "_rebuild_parameter"): Allowed("_rebuild_parameter", _parameter),
    **{("torch", marker.name.split(".")[1]): marker for marker in MARKERS},
}


class _Storages:
    """The persistent ids of one archive: each storage read once, checked."""

    def __init__(self, path: Path, archive: zipfile.ZipFile, prefix: str, budget) -> None:
        self.path, self.archive, self.prefix, self.budget = path, archive, prefix, budget
        self.order = "<"
        if f"{prefix}/byteorder" in archive.namelist():
            big = read_member(path, archive, archive.getinfo(f"{prefix}/byteorder"), 3, budget)
            self.order = ">" if big == b"big" else "<"
        self.read: dict[str, np.ndarray] = {}

    def __call__(self, pid: Any) -> np.ndarray:
        if not (isinstance(pid, tuple) and len(pid) == 5 and pid[0] == "storage"):
            raise PickleRefused(f"an unknown persistent id in data.pkl: {pid!r:.60}")
        _, marker, key, _location, count = pid
        if marker not in MARKERS:
            raise PickleRefused(f"a tensor of an unreadable type ({marker!r:.40})")
        if not isinstance(key, str) or type(count) is not int or count < 0:
            raise PickleRefused(f"a storage id {pid!r:.60}")
        if key not in self.read:
            dtype = MARKERS[marker].newbyteorder(self.order)
            name = f"{self.prefix}/data/{key}"
            try:
                info = self.archive.getinfo(name)
            except KeyError:
                raise PickleRefused(f"storage {key} has no member {name}") from None
            raw = read_member(self.path, self.archive, info, count * dtype.itemsize, self.budget)
            self.read[key] = np.frombuffer(raw, dtype=dtype, count=count)
        return self.read[key]


def load_pt(path: Path, archive: zipfile.ZipFile, budget: PickleBudget) -> Any:
    """What a torch.save archive holds, tensors as numpy arrays."""
    pickled = next(n for n in archive.namelist() if n.endswith("/data.pkl"))
    prefix = pickled.rsplit("/", 1)[0]
    info = archive.getinfo(pickled)
    data = read_member(path, archive, info, info.file_size, budget)
    storages = _Storages(path, archive, prefix, budget)
    return load_pickle(
        data, path, globals=GLOBALS, persistent_load=storages, budget=budget, what="data.pkl"
    )
