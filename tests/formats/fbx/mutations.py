"""Structure-aware damage to FBX files, for the tests and the fuzz target: a binary file's
node records found by a walk written here (apart from the plugin's parser), then one field
of one record changed (end offsets, counts, name lengths, type codes, array headers, zlib
payloads); an ASCII file's tokens changed (braces, array counts, numbers, long lines,
deep nesting). Each function takes a numpy Generator, so a seed names a mutant."""

from __future__ import annotations

import re
import struct
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

_SCALAR_WIDTH = {"Y": 2, "C": 1, "I": 4, "F": 4, "D": 8, "L": 8}
_ARRAY_CODES = "fdlibc"


@dataclass(frozen=True)
class Record:
    """One node record of a binary FBX file: where it and its fields are."""

    offset: int
    end: int
    count: int
    prop_bytes: int
    name: str
    props_at: int
    depth: int
    wide: bool

    @property
    def field_width(self) -> int:
        return 8 if self.wide else 4


@dataclass(frozen=True)
class Prop:
    """One property: where its type code is, the code, and for an array its header."""

    at: int
    code: str
    array_header: int | None = None  # where length, encoding, stored length begin
    encoding: int = 0
    stored: int = 0


def records(data: bytes) -> list[Record]:
    """Every node record, depth first, of a binary FBX file (of a damaged one, those up to
    the first record whose end does not lie after it and inside its parent)."""
    (version,) = struct.unpack_from("<I", data, 23)
    wide = version >= 7500
    head = struct.Struct("<QQQB" if wide else "<IIIB")
    out: list[Record] = []
    stack = [(27, len(data), 0)]
    while stack:
        pos, limit, depth = stack.pop()
        while pos + head.size <= limit:
            end, count, prop_bytes, name_len = head.unpack_from(data, pos)
            if end == 0 or not pos < end <= limit:  # a null record (or damage): the list ends
                break
            name = data[pos + head.size : pos + head.size + name_len].decode("ascii", "replace")
            props_at = pos + head.size + name_len
            out.append(Record(pos, end, count, prop_bytes, name, props_at, depth, wide))
            inner = props_at + prop_bytes
            if inner < end:
                stack.append((inner, end, depth + 1))
            pos = end
    return sorted(out, key=lambda r: r.offset)


def props(data: bytes, record: Record) -> list[Prop]:
    """The properties of one record (of a damaged one, those that lie inside it)."""
    out, pos = [], record.props_at
    for _ in range(record.count):
        if pos >= min(record.end, len(data)):
            break
        code = chr(data[pos])
        if code in _SCALAR_WIDTH:
            out.append(Prop(pos, code))
            pos += 1 + _SCALAR_WIDTH[code]
        elif code in "SR":
            (length,) = struct.unpack_from("<I", data, pos + 1)
            out.append(Prop(pos, code))
            pos += 5 + length
        else:
            _, encoding, stored = struct.unpack_from("<III", data, pos + 1)
            out.append(Prop(pos, code, pos + 1, encoding, stored))
            pos += 13 + stored
    return out


def _put(data: bytes, at: int, fmt: str, value: int) -> bytes:
    return data[:at] + struct.pack(fmt, value) + data[at + struct.calcsize(fmt) :]


def _wide(record: Record) -> str:
    return "<Q" if record.wide else "<I"


def _limit(record: Record) -> int:
    return (1 << 64) - 1 if record.wide else (1 << 32) - 1


def end_past_the_file(data, r, rng):
    return _put(data, r.offset, _wide(r), len(data) + int(rng.integers(1, 1 << 20)))


def end_before_the_node(data, r, rng):
    return _put(data, r.offset, _wide(r), int(rng.integers(0, r.offset + 1)))


def end_into_the_middle(data, r, rng):
    return _put(data, r.offset, _wide(r), int(rng.integers(r.offset + 1, max(r.end, r.offset + 2))))


def huge_property_count(data, r, rng):
    return _put(data, r.offset + r.field_width, _wide(r), _limit(r) - int(rng.integers(0, 16)))


def huge_property_bytes(data, r, rng):
    return _put(data, r.offset + 2 * r.field_width, _wide(r), _limit(r) - int(rng.integers(0, 16)))


def name_past_the_end(data, r, rng):
    at = r.offset + 3 * r.field_width
    return data[:at] + bytes([int(rng.integers(r.props_at - at, 256))]) + data[at + 1 :]


def unknown_type_code(data, r, rng):
    found = props(data, r)
    if not found:
        return huge_property_count(data, r, rng)
    at = found[int(rng.integers(len(found)))].at
    code = rng.choice(list(b"AEGHJKMNOPQTUVWXZaegjkmnopqrstuvwxyz!?\x00\xff"))
    return data[:at] + bytes([int(code)]) + data[at + 1 :]


def _arrays(data, r) -> list[Prop]:
    return [p for p in props(data, r) if p.array_header is not None]


def array_length_near_2_31(data, r, rng):
    arrays = _arrays(data, r)
    if not arrays:
        return unknown_type_code(data, r, rng)
    p = arrays[int(rng.integers(len(arrays)))]
    return _put(data, p.array_header, "<I", (1 << 31) - int(rng.integers(1, 4096)))


def array_stored_past_the_node(data, r, rng):
    arrays = _arrays(data, r)
    if not arrays:
        return huge_property_bytes(data, r, rng)
    p = arrays[int(rng.integers(len(arrays)))]
    return _put(data, p.array_header + 8, "<I", p.stored + int(rng.integers(1, 1 << 30)))


def zlib_corrupted(data, r, rng):
    packed = [p for p in _arrays(data, r) if p.encoding == 1 and p.stored > 4]
    if not packed:
        return array_length_near_2_31(data, r, rng)
    p = packed[int(rng.integers(len(packed)))]
    body = bytearray(data)
    start = p.array_header + 12
    for at in rng.integers(start, start + p.stored, size=int(rng.integers(1, 8))):
        body[int(at)] ^= int(rng.integers(1, 256))
    return bytes(body)


def zlib_inflates_past_its_length(data, r, rng):
    packed = [p for p in _arrays(data, r) if p.encoding == 1]
    if not packed:
        return zlib_corrupted(data, r, rng)
    p = packed[int(rng.integers(len(packed)))]
    (length,) = struct.unpack_from("<I", data, p.array_header)
    return _put(data, p.array_header, "<I", max(1, length // int(rng.integers(2, 64))))


RECORD_DAMAGE: dict[str, Callable] = {
    f.__name__: f
    for f in (
        end_past_the_file,
        end_before_the_node,
        end_into_the_middle,
        huge_property_count,
        huge_property_bytes,
        name_past_the_end,
        unknown_type_code,
        array_length_near_2_31,
        array_stored_past_the_node,
        zlib_corrupted,
        zlib_inflates_past_its_length,
    )
}


def at_version(data: bytes, version: int) -> bytes:
    return _put(data, 23, "<I", version)


def nested_empty_nodes(depth: int, wide: bool = False) -> bytes:
    """A file of ``depth`` nodes, each the only child of the one before: written record by
    record (no recursion), every end offset right."""
    version = 7500 if wide else 7400
    head = struct.Struct("<QQQB" if wide else "<IIIB")
    null = b"\0" * head.size
    record = head.size + 1  # a one-letter name, no properties
    total = 27 + depth * (record + head.size) + head.size
    parts = [b"Kaydara FBX Binary  \x00\x1a\x00", struct.pack("<I", version)]
    for k in range(depth):
        end = total - head.size - k * head.size
        parts.append(head.pack(end, 0, 0, 1) + b"N")
    parts.append(null * depth)  # each node's nested list closed
    parts.append(null)  # the top level closed
    return b"".join(parts)


def mutate_binary(data: bytes, rng: np.random.Generator) -> tuple[str, bytes]:
    """One structure-aware damage of a binary file, named."""
    found = records(data)
    roll = rng.random()
    if roll < 0.05:
        version = int(rng.choice([6100, 7000 - 1, 7800, 9999, 0, (1 << 32) - 1]))
        return f"version {version}", at_version(data, version)
    if roll < 0.08:
        return "nested empty nodes", nested_empty_nodes(int(rng.integers(65, 5000)))
    name = str(rng.choice(sorted(RECORD_DAMAGE)))
    record = found[int(rng.integers(len(found)))]
    return f"{name} at {record.name}@{record.offset}", RECORD_DAMAGE[name](data, record, rng)


# ---- ASCII ---------------------------------------------------------------------------

_COUNT = re.compile(r"\*\d+")
_NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


def mutate_ascii(text: str, rng: np.random.Generator) -> tuple[str, str]:
    """One structure-aware damage of an ASCII file, named."""
    kind = str(
        rng.choice(
            [
                "drop a brace",
                "extra brace",
                "huge array count",
                "a word for a number",
                "a very long line",
                "deep nesting",
                "cut short",
                "huge number",
            ]
        )
    )
    if kind in ("drop a brace", "extra brace"):
        braces = [m.start() for m in re.finditer(r"[{}]", text)]
        at = braces[int(rng.integers(len(braces)))]
        return kind, text[:at] + ("" if kind == "drop a brace" else "}}") + text[at + 1 :]
    if kind == "huge array count":
        counts = list(_COUNT.finditer(text)) or list(_NUMBER.finditer(text))
        m = counts[int(rng.integers(len(counts)))]
        return kind, text[: m.start()] + "*99999999" + text[m.end() :]
    if kind in ("a word for a number", "huge number"):
        numbers = list(_NUMBER.finditer(text))
        m = numbers[int(rng.integers(len(numbers)))]
        word = str(rng.choice(["abc", "nan", "inf", "1e999999", "--1", "0x1F", "1.2.3"]))
        if kind == "huge number":
            word = "9" * int(rng.integers(300, 20_000))
        return kind, text[: m.start()] + word + text[m.end() :]
    if kind == "a very long line":
        at = int(rng.integers(len(text)))
        filler = str(rng.choice(["x", "1,", '"', " ", "a: "])) * int(rng.integers(10_000, 200_000))
        return kind, text[:at] + filler + text[at:]
    if kind == "deep nesting":
        at = text.index("Objects:")
        depth = int(rng.integers(65, 5000))
        return kind, text[:at] + "N: {\n" * depth + "}\n" * depth + text[at:]
    return kind, text[: int(rng.integers(len(text)))]
