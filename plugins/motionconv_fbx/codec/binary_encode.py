"""A node tree encoded as binary FBX 7.4, as Autodesk's SDK lays it out: the 27-byte
header, node records with 32-bit end offsets, zlib-compressed arrays, a null record after
every nested list (a node with children, one marked ``block``, or one with neither
properties nor children), and the footer.

Each call keeps its own table of arrays already encoded (the key times every curve of a
take shares are compressed once), so calls in several threads share nothing.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

from ..facts import FOOTER_CODE, FOOTER_MAGIC, MAGIC, WRITTEN_VERSION
from .tree import Float32, Long, Node

_NULL = b"\0" * 13
_COMPRESS_FROM = 128  # bytes: smaller arrays are stored as they are
# Float arrays longer than this are stored as they are too: a take's key values barely
# compress (noise in the low bits), and deflating them was a third of a long write.
_FLOATS_STORED_FROM = 1 << 16
_ARRAY_CODES = {
    np.dtype("float64"): b"d",
    np.dtype("float32"): b"f",
    np.dtype("int64"): b"l",
    np.dtype("int32"): b"i",
    np.dtype("bool"): b"b",
}


def encode(top: list[Node]) -> bytes:
    """The whole file."""
    encoder = _Encoder()
    parts = [MAGIC, b"\x1a\x00", struct.pack("<I", WRITTEN_VERSION)]
    pos = sum(len(p) for p in parts)
    for node in top:
        blob = encoder.node(node, pos)
        parts.append(blob)
        pos += len(blob)
    parts.append(_NULL)
    pos += len(_NULL)
    parts.append(FOOTER_CODE)
    pos += len(FOOTER_CODE)
    pad = (16 - pos % 16) or 16  # to a 16-byte boundary, never none
    parts += [b"\0" * pad, struct.pack("<I", WRITTEN_VERSION), b"\0" * 120, FOOTER_MAGIC]
    return b"".join(parts)


class _Encoder:
    """One file's encoding: the arrays it has encoded, by identity."""

    def __init__(self) -> None:
        self.packed: dict[int, tuple[np.ndarray, bytes]] = {}

    def node(self, node: Node, pos: int) -> bytes:
        name = node.name.encode("ascii")
        props = b"".join(self.prop(p) for p in node.props)
        at = pos + 13 + len(name) + len(props)
        inner = []
        for child in node.children:
            blob = self.node(child, at)
            inner.append(blob)
            at += len(blob)
        if node.children or node.block or not node.props:
            inner.append(_NULL)
            at += len(_NULL)
        header = struct.pack("<IIIB", at, len(node.props), len(props), len(name))
        return header + name + props + b"".join(inner)

    def prop(self, value) -> bytes:
        if isinstance(value, np.ndarray):
            return self.array(value)
        return _scalar(value)

    def array(self, values: np.ndarray) -> bytes:
        known = self.packed.get(id(values))
        if known is not None and known[0] is values:
            return known[1]
        blob = _array_bytes(values)
        self.packed[id(values)] = (values, blob)
        return blob


def _scalar(value) -> bytes:
    if isinstance(value, bool):
        return b"C" + struct.pack("<B", value)
    if isinstance(value, Long):
        return b"L" + struct.pack("<q", value)
    if isinstance(value, (int, np.integer)):
        value = int(value)
        return (
            b"I" + struct.pack("<i", value)
            if -(2**31) <= value < 2**31
            else b"L" + struct.pack("<q", value)
        )
    if isinstance(value, Float32):
        return b"F" + struct.pack("<f", value)
    if isinstance(value, (float, np.floating)):
        return b"D" + struct.pack("<d", float(value))
    if isinstance(value, str):
        raw = value.encode("utf-8")
        return b"S" + struct.pack("<I", len(raw)) + raw
    if isinstance(value, bytes):
        return b"R" + struct.pack("<I", len(value)) + value
    raise TypeError(f"cannot encode {type(value).__name__} in FBX")


def _array_bytes(values: np.ndarray) -> bytes:
    values = np.ascontiguousarray(values).reshape(-1)
    code = _ARRAY_CODES[values.dtype]
    raw = values.astype(values.dtype.newbyteorder("<"), copy=False).tobytes()
    stored = values.dtype.kind == "f" and len(raw) >= _FLOATS_STORED_FROM
    if len(raw) >= _COMPRESS_FROM and not stored:
        packed = zlib.compress(raw, 1)
        return code + struct.pack("<III", values.size, 1, len(packed)) + packed
    return code + struct.pack("<III", values.size, 0, len(raw)) + raw
