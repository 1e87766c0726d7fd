"""Mutations of research files that know their pickles: an opcode swapped, a length or
memo index edited, a REDUCE, BUILD or other opcode spliced in at an opcode's boundary, an
opcode dropped, a global that would run code spliced in, and plain byte edits; each
family's container (the .npy header, the joblib compression, the .npz and .pt zips) is
rebuilt around what was mutated, so the mutation reaches the unpickler.

The fuzz families (tests/formats/smpl/test_research_fuzz.py, and the atheris targets of
tests/fuzz/fuzz_readers.py) start from the research files in tests/data/research.
"""

from __future__ import annotations

import io
import pickletools
import struct
import zipfile
import zlib
from pathlib import Path

import numpy as np

RESEARCH = Path(__file__).resolve().parent / "data" / "research"
# family: (seed file, the format it is read as)
FAMILIES = {
    "npy": ("mdm_results_3x60.npy", "joints"),
    "npy-plain": ("humanml3d_like_40.npy", "joints"),
    "npz": ("amass_like_8.npz", "smpl"),
    "pkl": ("aist_like_8.pkl", "smpl"),
    "joblib": ("wham_like_8.pkl", "smpl"),
    "pt": ("gvhmr_like_10.pt", "smpl"),
}
# opcodes whose argument is a fixed-width number (a length, a memo index, an integer)
NUMBER_ARGS = {
    "PROTO": 1, "BININT1": 1, "BININT2": 2, "BININT": 4, "LONG1": 1, "LONG4": 4,
    "BINPUT": 1, "LONG_BINPUT": 4, "BINGET": 1, "LONG_BINGET": 4,
    "SHORT_BINUNICODE": 1, "BINUNICODE": 4, "BINUNICODE8": 8, "SHORT_BINBYTES": 1,
    "BINBYTES": 4, "BINBYTES8": 8, "BYTEARRAY8": 8, "SHORT_BINSTRING": 1, "BINSTRING": 4,
    "FRAME": 8,
}  # fmt: skip
SPLICED = [b"R", b"b", b"0", b"2", b"t", b"s", b"u", b"e", b"a", b"(", b")", b"\x81", b"Q", b"\x94"]
NUMBERS = [0, 1, 2, 7, 255, 256, 65535, 2**31 - 1, 2**31, 2**32 - 1, 2**63, 2**64 - 1]
EXTREMES = [1e300, -1e300, 3e38, float("nan"), float("inf"), -float("inf"), 1e-310, 0.0, 1e9]
CODE = b"cposix\nsystem\nX\x04\x00\x00\x00trueR"  # os.system('true'): never to run


def opcodes(data: bytes, start: int = 0) -> list[tuple[int, str]]:
    """(position, name) of each opcode of the pickle at ``data[start:]``, as far as it
    parses (joblib's raw array bytes end the walk)."""
    out = []
    try:
        for op, _arg, pos in pickletools.genops(io.BytesIO(data[start:])):
            out.append((start + pos, op.name))
    except Exception:  # noqa: BLE001 (the rest is not opcodes)
        pass
    return out


def mutate_pickle(data: bytes, rng: np.random.Generator, start: int = 0) -> bytes:
    """One opcode-aware mutation of the pickle at ``data[start:]`` (or a byte edit)."""
    ops = opcodes(data, start)
    kind = rng.integers(7) if len(ops) > 2 else 6
    if kind == 0:  # two opcodes swapped
        (a, _), (b, _) = sorted(ops[i] for i in rng.choice(len(ops), 2, replace=False))
        return data[:a] + data[b : b + 1] + data[a + 1 : b] + data[a : a + 1] + data[b + 1 :]
    if kind == 1:  # a length, memo index or integer edited
        numbered = [(p, NUMBER_ARGS[n]) for p, n in ops if n in NUMBER_ARGS]
        if numbered:
            pos, width = numbered[rng.integers(len(numbered))]
            value = NUMBERS[rng.integers(len(NUMBERS))] % (1 << (8 * width))
            return data[: pos + 1] + value.to_bytes(width, "little") + data[pos + 1 + width :]
    at = ops[rng.integers(len(ops))][0] if ops else start
    if kind == 2:  # an opcode spliced in
        return data[:at] + SPLICED[rng.integers(len(SPLICED))] + data[at:]
    if kind == 3:  # an opcode dropped
        index = next(i for i, (p, _) in enumerate(ops) if p == at)
        end = ops[index + 1][0] if index + 1 < len(ops) else len(data)
        return data[:at] + data[end:]
    if kind == 4:  # a global that would run code
        return data[:at] + CODE + data[at:]
    if kind == 5:  # a run of opcodes duplicated
        end = min(len(data), at + int(rng.integers(1, 40)))
        return data[:end] + data[at:end] + data[end:]
    return byte_edit(data, rng, start)


def byte_edit(data: bytes, rng: np.random.Generator, start: int = 0) -> bytes:
    """One byte of ``data[start:]`` replaced, or a run of it cut out."""
    if len(data) <= start:
        return data
    pos = int(rng.integers(start, len(data)))
    if rng.random() < 0.2:
        return data[:pos] + data[pos + int(rng.integers(1, 64)) :]
    if rng.random() < 0.4:  # a number the data holds made extreme: float64 or float32
        value = EXTREMES[rng.integers(len(EXTREMES))]
        with np.errstate(over="ignore"):
            raw = np.array(value).astype("<f8" if rng.random() < 0.5 else "<f4").tobytes()
        return data[:pos] + raw + data[pos + len(raw) :]
    return data[:pos] + bytes([int(rng.integers(256))]) + data[pos + 1 :]


def _npy_start(data: bytes) -> int:
    size = (
        struct.unpack("<H", data[8:10])[0] if data[6] == 1 else struct.unpack("<I", data[8:12])[0]
    )
    return (10 if data[6] == 1 else 12) + size


def _rezip(members: dict[str, bytes]) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as archive:
        for name, raw in members.items():
            archive.writestr(name, raw)
    return out.getvalue()


def _npy_header_edit(raw: bytes, rng: np.random.Generator) -> bytes:
    """An .npy member's header with one number or type code changed."""
    start = _npy_start(raw) if raw.startswith(b"\x93NUMPY") else 0
    head = raw[:start]
    swaps = [
        (b"<f8", b"|O"),
        (b"<f8", b"<M8"),
        (b"<f4", b"<f8"),
        (b"<f4", b"|V4"),
        (b"(8,", b"(80000000000,"),
        (b"(40,", b"(4000000000000,"),
        (b"156)", b"-1)"),
        (b"22, 3)", b"22, 3, 0)"),
        (b"False", b"True"),
    ]
    old, new = swaps[rng.integers(len(swaps))]
    if old in head:
        head = head.replace(old, new, 1)
    return head + raw[start:]


def _object_member(rng: np.random.Generator) -> bytes:
    """An .npy member holding a pickled dict (AMASS SMPL-X's marker ids), mutated."""
    out = io.BytesIO()
    np.save(out, np.array({"markers": list(range(20)), "names": ["C7", "LFHD"]}, dtype=object))
    data = out.getvalue()
    return mutate_pickle(data, rng, _npy_start(data))


def mutate(family: str, data: bytes, rng: np.random.Generator) -> bytes:
    """One to three mutations of a seed of ``family``, its container rebuilt round them."""
    for _ in range(int(rng.integers(1, 4))):
        data = _mutate_once(family, data, rng)
    return data


def _mutate_once(family: str, data: bytes, rng: np.random.Generator) -> bytes:
    if family == "npy-plain" and rng.random() < 0.4:
        return _npy_header_edit(data, rng)
    if family in ("npy", "npy-plain", "pkl"):
        start = _npy_start(data) if data.startswith(b"\x93NUMPY") else 0
        return mutate_pickle(data, rng, start)
    if family == "joblib":
        if rng.random() < 0.2:  # the compressed stream itself
            return byte_edit(data, rng)
        try:
            plain = zlib.decompress(data)
        except zlib.error:
            return byte_edit(data, rng)
        return zlib.compress(mutate_pickle(plain, rng), 3)
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            members = {n: archive.read(n) for n in archive.namelist()}
    except Exception:  # noqa: BLE001 (already no zip: edit its bytes)
        return byte_edit(data, rng)
    if rng.random() < 0.15:  # the zip's own bytes (its headers, sizes)
        return byte_edit(data, rng)
    names = list(members)
    if family == "pt":
        pickled = next((n for n in names if n.endswith("data.pkl")), names[0])
        if rng.random() < 0.75:
            members[pickled] = mutate_pickle(members[pickled], rng)
        else:  # a storage cut short or grown
            key = names[rng.integers(len(names))]
            members[key] = members[key][: int(rng.integers(len(members[key]) + 1))]
        return _rezip(members)
    name = names[rng.integers(len(names))]
    if rng.random() < 0.3:
        members[name] = _object_member(rng)
    elif rng.random() < 0.5:
        members[name] = _npy_header_edit(members[name], rng)
    else:
        members[name] = byte_edit(members[name], rng)
    return _rezip(members)


def seed(family: str) -> tuple[bytes, str, str]:
    """(the seed's bytes, its file name, the format it is read as) of a family."""
    name, fmt = FAMILIES[family]
    return (RESEARCH / name).read_bytes(), name, fmt
