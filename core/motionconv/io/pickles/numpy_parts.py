"""numpy's dtypes, arrays and scalars made anew from the parts a pickle gives, each part
checked: a dtype from its type code and the layout its state describes (never the flags
the state claims), an array only of a plain dtype from exactly its bytes, or of objects
from a list of what the machine already built.

Plain: bool, int, uint, float, complex, fixed-width bytes and str, and structured or
sub-array dtypes made only of those. Nothing else reaches raw bytes.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from .base import Refused

PLAIN_KINDS = frozenset("biufcSU")
CODE = re.compile(r"[<>|=]?([biufcSUVO])(\d{0,7})")
LARGEST_ITEM = 1 << 24  # bytes in one element: a damaged size, not a record
LARGEST_NDIM = 32  # numpy's own limit


def is_plain_dtype(dtype: Any) -> bool:
    """Whether ``dtype`` holds only numbers, bools and fixed-width text (no objects, no
    raw void, no datetimes), through its fields and sub-arrays."""
    if not isinstance(dtype, np.dtype) or dtype.hasobject:
        return False
    if dtype.fields is not None:
        return all(is_plain_dtype(f[0]) for f in dtype.fields.values())
    if dtype.subdtype is not None:
        return is_plain_dtype(dtype.subdtype[0])
    return dtype.kind in PLAIN_KINDS


def dtype_from_code(code: Any) -> np.dtype:
    """The dtype ``numpy.dtype(code)`` names: a type code such as 'f8', 'U5', 'V10'."""
    if isinstance(code, bytes):
        code = code.decode("latin1")
    match = CODE.fullmatch(code) if isinstance(code, str) else None
    if match is None:
        raise Refused(f"a dtype of type code {code!r:.30} (only numbers, text and records)")
    return np.dtype(code)


def _byte_order(base: np.dtype, order: Any) -> np.dtype:
    if order not in ("<", ">", "|", "="):
        raise Refused(f"a dtype byte order {order!r:.10}")
    if order in "<>" and base.itemsize > 1 and base.kind in "biufcU":
        return base.newbyteorder(order)
    return base


def _checked_field_dtype(value: Any) -> np.dtype:
    if not isinstance(value, np.dtype):
        raise Refused("a record field whose type is not a dtype")
    return value


def dtype_from_state(base: np.dtype, state: Any) -> np.dtype:
    """The dtype a BUILD state describes, made anew: numpy's state is (version, byte
    order, sub-array, names, fields, item size, alignment, flags[, metadata]); the flags
    and metadata are never used."""
    if not isinstance(state, tuple) or len(state) not in (8, 9):
        raise Refused("a dtype state that is not numpy's 8 or 9 fields")
    _version, order, subarray, names, fields, itemsize, _align, _flags = state[:8]
    if not isinstance(itemsize, int) or itemsize > LARGEST_ITEM:
        raise Refused(f"a dtype of {itemsize!r:.20} bytes")
    if names is not None:
        return _record(names, fields, itemsize)
    if subarray is not None:
        if not (isinstance(subarray, tuple) and len(subarray) == 2):
            raise Refused("a sub-array dtype that is not (dtype, shape)")
        inner, shape = _checked_field_dtype(subarray[0]), _shape(subarray[1])
        if int(np.prod(shape, dtype=object)) * inner.itemsize > LARGEST_ITEM:
            raise Refused("a sub-array dtype too large for one element")
        return np.dtype((inner, shape))
    if base.kind in "SU" and itemsize >= 0:
        width = itemsize // 4 if base.kind == "U" else itemsize
        base = np.dtype(f"{base.kind}{width}")
    return _byte_order(base, order)


def _record(names: Any, fields: Any, itemsize: int) -> np.dtype:
    if not (isinstance(names, tuple) and isinstance(fields, dict)):
        raise Refused("a record dtype whose names or fields are not a tuple and a dict")
    formats, offsets = [], []
    for name in names:
        field = fields.get(name) if isinstance(name, str) else None
        if not (isinstance(field, tuple) and len(field) in (2, 3)):
            raise Refused(f"a record dtype without its field {name!r:.30}")
        dtype, offset = _checked_field_dtype(field[0]), field[1]
        if not (isinstance(offset, int) and 0 <= offset <= itemsize - dtype.itemsize):
            raise Refused(f"a record field {name!r:.30} outside its record")
        formats.append(dtype)
        offsets.append(offset)
    return np.dtype(
        {"names": list(names), "formats": formats, "offsets": offsets, "itemsize": itemsize}
    )


def _shape(value: Any) -> tuple[int, ...]:
    if isinstance(value, int) and not isinstance(value, bool):
        value = (value,)
    if not (isinstance(value, tuple) and len(value) <= LARGEST_NDIM):
        raise Refused(f"an array shape {value!r:.40}")
    if not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in value):
        raise Refused(f"an array shape {value!r:.40}")
    return value


def _count(shape: tuple[int, ...]) -> int:
    count = 1
    for n in shape:  # Python integers: a damaged shape cannot wrap round
        count *= n
    return count


def _raw(data: Any) -> bytes | bytearray:
    if isinstance(data, str):  # a Python 2 pickle's str, read as latin-1
        return data.encode("latin1")
    if isinstance(data, (bytes, bytearray)):
        return data
    raise Refused(f"array data that is a {type(data).__name__}, not bytes")


def _from_bytes(data: Any, dtype: Any, shape: tuple[int, ...], fortran: bool) -> np.ndarray:
    if not is_plain_dtype(dtype):
        raise Refused(f"an array of dtype {dtype!s:.40} from raw bytes (only plain dtypes)")
    raw, count = _raw(data), _count(shape)
    if len(raw) != count * dtype.itemsize:
        raise Refused(
            f"array data of {len(raw)} bytes for shape {shape} of {dtype} "
            f"({count * dtype.itemsize} bytes)"
        )
    if count == 0 or dtype.itemsize == 0:
        if count > 1 << 20:
            raise Refused(f"an array of {count} empty elements")
        return np.zeros(shape, dtype=dtype)
    flat = np.frombuffer(raw, dtype=dtype, count=count)
    out = flat.reshape(shape, order="F" if fortran else "C")
    return out.copy(order="K") if isinstance(raw, bytes) else out


def _from_objects(items: Any, shape: tuple[int, ...], fortran: bool) -> np.ndarray:
    if not isinstance(items, list) or len(items) != _count(shape):
        raise Refused(f"an array of objects whose items do not fill its shape {shape}")
    out = np.empty(len(items), dtype=object)
    for i, item in enumerate(items):  # one by one: numpy would read lists as axes
        out[i] = item
    return out.reshape(shape, order="F" if fortran else "C")


def array_from_state(state: Any) -> np.ndarray:
    """The array an ndarray's BUILD state describes: ((version,) shape, dtype, fortran,
    data), data the raw bytes of a plain dtype or the list of an object array's items."""
    if isinstance(state, tuple) and len(state) == 5:
        state = state[1:]
    if not (isinstance(state, tuple) and len(state) == 4):
        raise Refused("an array state that is not numpy's")
    shape, dtype, fortran, data = state
    shape = _shape(shape)
    if not isinstance(dtype, np.dtype):
        raise Refused("an array whose dtype is not a dtype")
    if dtype == np.dtype(object):
        if not isinstance(data, list):
            raise Refused("an array of dtype object from raw bytes (only plain dtypes)")
        return _from_objects(data, shape, bool(fortran))
    return _from_bytes(data, dtype, shape, bool(fortran))


def scalar(dtype: Any, data: Any = None) -> Any:
    """``numpy...scalar(dtype, bytes)``: a plain dtype and exactly its item size of bytes."""
    if not is_plain_dtype(dtype):
        raise Refused(f"a scalar of dtype {dtype!s:.40} (only plain dtypes)")
    raw = _raw(data)
    if len(raw) != dtype.itemsize or dtype.itemsize == 0:
        raise Refused(f"a scalar of {len(raw)} bytes for dtype {dtype} ({dtype.itemsize})")
    return np.frombuffer(raw, dtype=dtype, count=1)[0]


def frombuffer(data: Any, dtype: Any, shape: Any, order: Any = "C") -> np.ndarray:
    """``numpy...numeric._frombuffer`` (protocol 5's arrays): a plain dtype, exactly the
    bytes of its shape."""
    if order not in ("C", "F"):
        raise Refused(f"an array order {order!r:.10}")
    return _from_bytes(data, dtype, _shape(shape), order == "F")
