"""Damaged FBX files: one line naming the file and the node (or byte), exit 1, no output
left behind, no hang; and random damage raises nothing but MotionConvError."""

from __future__ import annotations

import re
import struct
import time
import warnings
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import motionconv
from motionconv import MotionConvError
from motionconv.commands.main import main
from motionconv_fbx.codec import binary_encode as encode
from motionconv_fbx.codec import binary_parse as binary
from motionconv_fbx.codec.tree import Node

from ...support import CORPUS


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> bytes:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        motion = motionconv.read(CORPUS / "biovision-example-bvhio" / "example.bvh")
    path = tmp_path_factory.mktemp("fbx") / "good.fbx"
    motionconv.write(motion, path, mesh=False)
    return path.read_bytes()


def tree_of(data: bytes) -> list[Node]:
    return binary.parse(Path("x.fbx"), data).root.children


def rebuilt(data: bytes, edit) -> bytes:
    nodes = tree_of(data)
    edit({n.name: n for n in nodes})
    return encode.encode(nodes)


def first_curve(sections) -> Node:
    return next(o for o in sections["Objects"].children if o.name == "AnimationCurve")


def with_nan_key(sections) -> None:
    values = first_curve(sections).find("KeyValueFloat")
    values.props[0] = values.props[0].copy()
    values.props[0][1] = np.nan


def with_cycle(sections) -> None:
    models = [o.props[0] for o in sections["Objects"].children if o.name == "Model"]
    sections["Connections"].add("C", "OO", encode.Long(models[0]), encode.Long(models[-1]))
    # the first model now hangs from the last, which hangs (through its chain) from it
    for c in list(sections["Connections"].children):
        if c.props[1] == models[0] and c.props[2] == 0:
            sections["Connections"].children.remove(c)


def with_missing_object(sections) -> None:
    sections["Connections"].add("C", "OO", encode.Long(424242), encode.Long(0))


def with_short_key_values(sections) -> None:
    values = first_curve(sections).find("KeyValueFloat")
    values.props[0] = values.props[0][:-1]


def at_version(data: bytes, version: int) -> bytes:
    return data[:23] + struct.pack("<I", version) + data[27:]


def node_end_past_the_file(data: bytes) -> bytes:
    return data[:27] + struct.pack("<I", len(data) + 1000) + data[31:]


def array_longer_than_the_file(data: bytes) -> bytes:
    at = data.index(b"KeyTime") + len(b"KeyTime") + 1  # the array's type code, then length
    return data[:at] + struct.pack("<I", 1 << 30) + data[at + 4 :]


DAMAGE = {
    "truncated": (lambda d: d[: len(d) // 2], "truncated"),
    "no magic": (lambda d: b"Kaydara FBX Text" + d[16:], "not an FBX file"),
    "too new": (lambda d: at_version(d, 8100), "version 8.1 is not read"),
    "FBX 6": (lambda d: at_version(d, 6100), "version 6.1 is not read"),
    "node end outside": (node_end_past_the_file, "outside its parent"),
    "array past the file": (array_longer_than_the_file, "array"),
    "NaN key": (lambda d: rebuilt(d, with_nan_key), "AnimationCurve .*: a key value is not"),
    "short values": (lambda d: rebuilt(d, with_short_key_values), "key times for"),
    "cycle": (lambda d: rebuilt(d, with_cycle), "cycle"),
    "missing object": (lambda d: rebuilt(d, with_missing_object), "object 424242, which does not"),
}


@pytest.mark.parametrize("name", sorted(DAMAGE))
def test_each_damage_is_one_line_and_leaves_nothing(good, tmp_path, capsys, name):
    damage, message = DAMAGE[name]
    src, out = tmp_path / "bad.fbx", tmp_path / "out.bvh"
    src.write_bytes(damage(good))
    start = time.perf_counter()
    assert main(["convert", str(src), str(out)]) == 1
    assert time.perf_counter() - start < 10
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(src) in err[0] and "Traceback" not in err[0], err
    assert "internal error" not in err[0]
    assert re.search(message, err[0]), err[0]
    assert not out.exists() and [p.name for p in tmp_path.iterdir()] == ["bad.fbx"]


def test_a_zlib_stream_that_inflates_past_its_length_is_refused(good, tmp_path, monkeypatch):
    nodes = tree_of(good)
    objects = next(n for n in nodes if n.name == "Objects")
    times = first_curve({"Objects": objects}).find("KeyTime").props[0]
    plain = encode._array_bytes

    def bomb(values):  # the curve's key times as a stream four times their length
        if values is not times:
            return plain(values)
        packed = zlib.compress(bytes(4 * values.nbytes))
        return b"l" + struct.pack("<III", values.size, 1, len(packed)) + packed

    monkeypatch.setattr(encode, "_array_bytes", bomb)
    src = tmp_path / "bomb.fbx"
    src.write_bytes(encode.encode(nodes))
    with pytest.raises(motionconv.ReadError, match="inflates to .* bytes, not"):
        motionconv.read(src)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_random_damage_raises_only_motionconv_errors(good, tmp_path_factory, data):
    blob = bytearray(good)
    for _ in range(data.draw(st.integers(1, 4))):
        kind = data.draw(st.sampled_from(["flip", "cut", "zero"]))
        at = data.draw(st.integers(0, len(blob) - 1))
        if kind == "flip":
            blob[at] ^= 1 << data.draw(st.integers(0, 7))
        elif kind == "cut":
            del blob[at : at + data.draw(st.integers(1, 64))]
        else:
            blob[at : at + 4] = bytes(4)
    path = tmp_path_factory.mktemp("fuzz") / "m.fbx"
    path.write_bytes(bytes(blob))
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            motionconv.read(path)
        except MotionConvError:
            pass
    assert time.perf_counter() - start < 5
