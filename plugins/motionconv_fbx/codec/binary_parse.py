"""Binary FBX parsed into a node tree, every size checked against the bytes there are.

Layout: a 27-byte header (``Kaydara FBX Binary  \\0``, 0x1A 0x00, the version as uint32),
then node records: end offset, property count and property bytes (uint32, or uint64 from
version 7500 on), a name, the properties, and nested records closed by a null record.
Arrays may be zlib-compressed. A size that points past its node or the file, an array
larger than its bytes can hold, a zlib stream that expands past its declared length or
nesting too deep is one ReadError naming the byte offset and the node.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

from motionconv.plugin_api import ReadError

from ..facts import HEADER_BYTES, MAGIC, NEWEST_READ, OLDEST_READ, WIDE_RECORDS_FROM
from .tree import Document, Float32, Long, Node

MAX_DEPTH = 64
ZLIB_MOST_RATIO = 1100  # deflate never expands more than 1032:1
_SCALARS = {"Y": "<i2", "C": "<u1", "I": "<i4", "F": "<f4", "D": "<f8", "L": "<i8"}
_ARRAYS = {"f": "<f4", "d": "<f8", "l": "<i8", "i": "<i4", "b": "<u1", "c": "<u1"}
_KEEP = {"C": bool, "L": Long, "F": Float32}  # the width a value had, for a faithful re-encoding


def _same(value):
    return value


def is_binary(head: bytes) -> bool:
    return head.startswith(MAGIC[:18])


def parse(path: Path, data: bytes) -> Document:
    """The document in ``data`` (the whole file)."""
    if len(data) < HEADER_BYTES or not data.startswith(MAGIC):
        raise ReadError(path, "not a binary FBX file (no 'Kaydara FBX Binary' header)")
    (version,) = struct.unpack_from("<I", data, 23)
    if not OLDEST_READ <= version <= NEWEST_READ:
        raise ReadError(
            path,
            f"FBX version {version / 1000:g} is not read (FBX {OLDEST_READ / 1000:g} to "
            f"{NEWEST_READ / 1000:g}); re-export it as FBX 7.4",
            field="header",
        )
    parser = _Parser(path, data, version >= WIDE_RECORDS_FROM)
    children, _ = parser.nodes(HEADER_BYTES, len(data), 0, top=True)
    return Document(version, True, Node("", [], children))


class _Parser:
    def __init__(self, path: Path, data: bytes, wide: bool) -> None:
        self.path, self.data, self.wide = path, data, wide
        self.record = struct.Struct("<QQQB" if wide else "<IIIB")
        self.null = b"\0" * self.record.size

    def fail(self, offset: int, name: str, message: str) -> ReadError:
        where = f"byte {offset}" + (f", node {name!r}" if name else "")
        return ReadError(self.path, f"{message} (damaged or truncated FBX?)", field=where)

    def nodes(self, pos: int, end: int, depth: int, top: bool = False) -> tuple[list[Node], int]:
        """The records from ``pos`` up to a null record (or, at the top, the file's end)."""
        if depth > MAX_DEPTH:
            raise self.fail(pos, "", f"nodes nested more than {MAX_DEPTH} deep")
        out: list[Node] = []
        size = self.record.size
        while True:
            if pos + size > end:
                if top:
                    return out, pos
                raise self.fail(pos, "", "a node list runs past its parent's end")
            if self.data[pos : pos + size] == self.null:
                return out, pos + size
            node, pos = self.node(pos, end, depth)
            out.append(node)

    def node(self, pos: int, end: int, depth: int) -> tuple[Node, int]:
        node_end, count, prop_bytes, name_len = self.record.unpack_from(self.data, pos)
        start = pos + self.record.size
        name = self.data[start : start + name_len].decode("ascii", "replace")
        if not pos < node_end <= end:
            raise self.fail(pos, name, f"the node ends at byte {node_end}, outside its parent")
        props_at = start + name_len
        if props_at + prop_bytes > node_end:
            raise self.fail(pos, name, "the node's properties run past its end")
        props = self.props(props_at, props_at + prop_bytes, count, name)
        node = Node(name, props, [], pos)
        inner = props_at + prop_bytes
        if inner < node_end:
            node.block = True
            node.children, inner = self.nodes(inner, node_end, depth + 1)
            if inner != node_end:
                raise self.fail(pos, name, "the node's children end before the node does")
        return node, node_end

    def props(self, pos: int, end: int, count: int, name: str) -> list:
        out = []
        data = self.data
        for _ in range(count):
            if pos >= end:
                raise self.fail(pos, name, "fewer properties than the node declares")
            code = chr(data[pos])
            pos += 1
            if code in _SCALARS:
                fmt = _SCALARS[code]
                width = int(fmt[-1])
                if pos + width > end:
                    raise self.fail(pos, name, "a property runs past its node")
                value = np.frombuffer(data, fmt, 1, pos)[0].item()
                out.append(_KEEP.get(code, _same)(value))
                pos += width
            elif code in _ARRAYS:
                value, pos = self.array(pos, end, code, name)
                out.append(value)
            elif code in "SR":
                if pos + 4 > end:
                    raise self.fail(pos, name, "a property runs past its node")
                (length,) = struct.unpack_from("<I", data, pos)
                pos += 4
                if pos + length > end:
                    raise self.fail(pos, name, f"a string of {length} bytes runs past its node")
                raw = bytes(data[pos : pos + length])
                out.append(raw.decode("utf-8", "replace") if code == "S" else raw)
                pos += length
            else:
                raise self.fail(pos - 1, name, f"unknown property type {code!r}")
        return out

    def array(self, pos: int, end: int, code: str, name: str) -> tuple[np.ndarray, int]:
        if pos + 12 > end:
            raise self.fail(pos, name, "an array header runs past its node")
        length, encoding, stored = struct.unpack_from("<III", self.data, pos)
        pos += 12
        dtype = np.dtype(_ARRAYS[code])
        want = length * dtype.itemsize
        if pos + stored > end:
            raise self.fail(pos, name, f"an array of {stored} bytes runs past its node")
        raw = memoryview(self.data)[pos : pos + stored]  # no copy of a long array
        if encoding == 0:
            if stored != want:
                raise self.fail(pos, name, f"an array of {length} values stored in {stored} bytes")
        elif encoding == 1:
            if want > ZLIB_MOST_RATIO * stored + 64:
                raise self.fail(
                    pos, name, f"an array claims {length} values from {stored} compressed bytes"
                )
            inflate = zlib.decompressobj()
            try:
                raw = inflate.decompress(raw, want + 1)
            except zlib.error as exc:
                raise self.fail(pos, name, f"a compressed array does not inflate ({exc})") from None
            if len(raw) != want:
                raise self.fail(
                    pos, name, f"a compressed array inflates to {len(raw)} bytes, not {want}"
                )
        else:
            raise self.fail(pos, name, f"unknown array encoding {encoding}")
        values = np.frombuffer(raw, dtype, length).astype(dtype.newbyteorder("="), copy=False)
        return (values.astype(bool) if code == "b" else values), pos + stored
