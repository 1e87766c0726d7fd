"""Reading ``joblib.dump`` files without running what they carry (joblib installed).

joblib writes a pickle in which each numpy array is a ``NumpyArrayWrapper`` followed by
its raw bytes. Its own unpickler reads those bytes; this one lets it, and allows nothing
else beyond ``safe_load.ALLOWED``: an array of Python objects (a nested pickle) goes
through the restricted unpickler, and any other class is refused by name.
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

from joblib import numpy_pickle

from motionconv.plugin_api import ReadError

from . import safe_load

WRAPPER = ("joblib.numpy_pickle", "NumpyArrayWrapper")


class _Restricted(numpy_pickle.NumpyUnpickler):
    dispatch = numpy_pickle.NumpyUnpickler.dispatch.copy()

    def __init__(self, path: Path, stream) -> None:
        super().__init__(str(path), stream, ensure_native_byte_order=True)
        self._path = path

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) == WRAPPER or (module, name) in safe_load.ALLOWED:
            return super().find_class(module, name)
        return safe_load._Restricted(self.file_handle, self._path).find_class(module, name)

    def load_build(self) -> None:
        state, wrapper = self.stack[-1], self.stack[-2]
        dtype = state.get("dtype") if isinstance(state, dict) else None
        if isinstance(wrapper, numpy_pickle.NumpyArrayWrapper) and getattr(
            dtype, "hasobject", False
        ):
            self.stack.pop()
            self.stack[-1] = safe_load.unpickle(self.file_handle, self._path)
            return
        super().load_build()

    dispatch[pickle.BUILD[0]] = load_build


def load(path: Path) -> Any:
    """What a joblib file holds (compressed or not)."""

    def unpickled() -> Any:
        with open(path, "rb") as fh:
            with numpy_pickle._validate_fileobject_and_memmap(fh, str(path)) as (stream, _):
                if isinstance(stream, str):
                    raise ReadError(
                        path,
                        "a joblib file from before joblib 0.10 (its arrays in files beside "
                        "it): not read",
                    )
                return _Restricted(path, stream).load()

    return safe_load.guarded(path, "joblib file", unpickled)
