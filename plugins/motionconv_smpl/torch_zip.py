"""PyTorch's ``torch.save`` files (GVHMR's ``hmr4d_results.pt``) read without PyTorch and
without running what they carry.

Such a file is a zip: ``<name>/data.pkl`` pickles the saved object, each tensor as a call
of ``torch._utils._rebuild_tensor_v2`` on a storage named by a persistent id
(``("storage", torch.FloatStorage, key, location, count)``) whose bytes are the member
``<name>/data/<key>``. The restricted unpickler here allows those two names (rebuilding
the tensor as a numpy array from its storage, offset, size and stride), the typed
storages and ``collections.OrderedDict``; anything else is refused by name.
"""

from __future__ import annotations

import collections
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from motionconv.plugin_api import ReadError

from . import safe_load

# torch's typed storages, as torch.save names them, and their numpy types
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


def is_torch_zip(names: list[str]) -> bool:
    """Whether a zip's member names are a torch.save archive's."""
    return any(n.endswith("/data.pkl") for n in names)


def _rebuild(storage, offset, size, stride, *_ignored) -> np.ndarray:
    """A tensor as a numpy array: ``size`` elements of ``storage`` from ``offset`` on,
    ``stride`` elements apart along each axis."""
    if not isinstance(storage, np.ndarray):
        raise ValueError("a tensor without its storage")
    size, stride = tuple(int(s) for s in size), tuple(int(s) for s in stride)
    if size and any(s < 0 for s in size + stride):
        raise ValueError("a negative size or stride")
    last = offset + sum((n - 1) * s for n, s in zip(size, stride, strict=True) if n > 0)
    if offset < 0 or (size and min(size) > 0 and last >= len(storage)):
        raise ValueError("a tensor reaches past its storage")
    item = storage.itemsize
    view = np.lib.stride_tricks.as_strided(
        storage[offset:], shape=size, strides=tuple(s * item for s in stride)
    )
    return np.array(view)


class _Unpickler(safe_load._Restricted):
    def __init__(self, stream, path: Path, archive: zipfile.ZipFile, prefix: str) -> None:
        super().__init__(stream, path)
        self._archive, self._prefix = archive, prefix
        self._storages: dict[str, np.ndarray] = {}

    def find_class(self, module: str, name: str) -> Any:
        if module == "torch._utils" and name == "_rebuild_tensor_v2":
            return _rebuild
        if module == "torch" and name in STORAGES:
            return STORAGES[name]
        if module == "collections" and name == "OrderedDict":
            return collections.OrderedDict
        return super().find_class(module, name)

    def persistent_load(self, pid: Any) -> Any:
        if not (isinstance(pid, tuple) and len(pid) == 5 and pid[0] == "storage"):
            raise ReadError(self._path, f"an unknown persistent id in data.pkl: {pid!r:.60}")
        _, dtype, key, _, count = pid
        if dtype not in STORAGES.values():
            raise ReadError(self._path, f"a tensor of an unreadable type ({dtype!r:.40})")
        key = str(key)
        if key not in self._storages:
            data = self._archive.read(f"{self._prefix}/data/{key}")
            need = int(count) * np.dtype(dtype).itemsize
            if len(data) < need:
                raise ReadError(self._path, f"storage {key} holds {len(data)} of {need} bytes")
            self._storages[key] = np.frombuffer(data[:need], dtype=dtype)
        return self._storages[key]


def load_pt(path: Path, archive: zipfile.ZipFile) -> Any:
    """What a torch.save archive holds, tensors as numpy arrays."""
    names = archive.namelist()
    pickled = next(n for n in names if n.endswith("/data.pkl"))
    prefix = pickled.rsplit("/", 1)[0]

    def unpickled() -> Any:
        with archive.open(pickled) as stream:
            return _Unpickler(stream, path, archive, prefix).load()

    return safe_load.guarded(path, "torch file", unpickled)
