"""What a pickle's globals may resolve to: stand-ins of ours, never the named callables.

A global (``numpy.dtype``, ``builtins.set``) resolves to an ``Allowed``: what REDUCE and
NEWOBJ on it make, each a function of ours that checks its arguments. An object that the
file then fills with BUILD is a ``Pending``: BUILD hands it the state, and it returns the
finished object, made anew from checked parts (the state is never set on anything).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from . import graph, numpy_parts
from .base import Pending, Refused


@dataclass(frozen=True)
class Allowed:
    """A global a pickle may name: ``reduce(*args)`` is what ``REDUCE`` on it makes,
    ``newobj(*args)`` what ``NEWOBJ`` makes; a marker (``numpy.ndarray``) has neither."""

    name: str
    reduce: Callable[..., Any] | None = None
    newobj: Callable[..., Any] | None = None

    def __repr__(self) -> str:
        return self.name


# numpy.ndarray named as _reconstruct's subtype (the only use a pickle has for it)
NDARRAY = Allowed("numpy.ndarray")


class PendingDtype(Pending):
    """``numpy.dtype(code, align, copy)``, finished by its BUILD state."""

    def __init__(self, code: Any) -> None:
        self.base = numpy_parts.dtype_from_code(code)

    def build(self, state: Any, machine: Any) -> Any:
        return numpy_parts.dtype_from_state(self.base, state)


class PendingArray(Pending):
    """``_reconstruct(ndarray, shape, typecode)``, finished by its BUILD state."""

    def build(self, state: Any, machine: Any) -> Any:
        return numpy_parts.array_from_state(state)


def _reconstruct(subtype: Any, _shape: Any = None, _typecode: Any = None) -> PendingArray:
    if subtype is not NDARRAY:
        raise Refused(f"an array of the subclass {subtype!r:.60} (only numpy.ndarray is read)")
    return PendingArray()


def _dtype(code: Any, _align: Any = False, _copy: Any = True) -> PendingDtype:
    return PendingDtype(code)


def _bytes(*args: Any) -> bytes:
    if args:  # protocol 2 writes b'' as bytes(); anything else is not how pickle writes
        raise Refused("bytes() with arguments")
    return b""


def _bytearray(data: Any = b"", encoding: Any = None) -> bytearray:
    if isinstance(data, str) and encoding in ("latin1", "latin-1"):
        return bytearray(data.encode("latin1"))
    if isinstance(data, (bytes, bytearray)) and encoding is None:
        return bytearray(data)
    raise Refused("bytearray() of anything but bytes or a latin-1 string")


def _encode(text: Any, encoding: Any = None) -> bytes:
    """``_codecs.encode(str, 'latin1')``: how protocol 2 writes bytes; nothing else."""
    if isinstance(text, str) and encoding in ("latin1", "latin-1"):
        return text.encode("latin1")
    raise Refused(f"_codecs.encode with {encoding!r:.20} (only latin1, as protocol 2 writes)")


def _set(items: Any = ()) -> set:
    if not isinstance(items, (list, tuple, set, frozenset)):
        raise Refused("set() of anything but a list")
    return set(map(graph.key, items))


def _frozenset(items: Any = ()) -> frozenset:
    return frozenset(_set(items))


def _complex(real: Any = 0.0, imag: Any = 0.0) -> complex:
    if not all(isinstance(v, (int, float)) for v in (real, imag)):
        raise Refused("complex() of anything but two numbers")
    return complex(real, imag)


def _ordered_dict(*args: Any) -> dict:
    if args:  # OrderedDict pickles as OrderedDict() and SETITEMS
        raise Refused("OrderedDict() with arguments")
    return {}


def _numpy_globals() -> dict[tuple[str, str], Allowed]:
    out: dict[tuple[str, str], Allowed] = {}
    for core in ("numpy.core", "numpy._core"):  # numpy 1 and 2 pickle under these
        out[(f"{core}.multiarray", "_reconstruct")] = Allowed("_reconstruct", _reconstruct)
        out[(f"{core}.multiarray", "scalar")] = Allowed("scalar", numpy_parts.scalar)
        out[(f"{core}.numeric", "_frombuffer")] = Allowed("_frombuffer", numpy_parts.frombuffer)
    out[("numpy", "ndarray")] = NDARRAY
    out[("numpy", "dtype")] = Allowed("numpy.dtype", _dtype)
    return out


# Every container's globals: numpy's arrays, dtypes and scalars, and the builtins that
# pickle itself writes for sets, bytes (protocol 2) and the like.
BASE_GLOBALS: dict[tuple[str, str], Allowed] = {
    **_numpy_globals(),
    ("builtins", "set"): Allowed("set", _set),
    ("builtins", "frozenset"): Allowed("frozenset", _frozenset),
    ("builtins", "complex"): Allowed("complex", _complex),
    ("builtins", "bytearray"): Allowed("bytearray", _bytearray),
    ("builtins", "bytes"): Allowed("bytes", _bytes),
    ("_codecs", "encode"): Allowed("_codecs.encode", _encode),
    ("collections", "OrderedDict"): Allowed("OrderedDict", _ordered_dict),
}
