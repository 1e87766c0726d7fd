"""Property-based tests (hypothesis): mutated files raise only MotionConvError, quickly;
random valid motions survive every writer -> reader round trip."""

from __future__ import annotations

import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import motionconv
from motionconv import Motion, MotionConvError, Skeleton
from motionconv_arkit.synthetic import Performance, timestamps, write_capture

from ..support import CORPUS, assert_same_positions, require_module

BVH_SEED = (CORPUS / "biovision-example-bvhio" / "example.bvh").read_bytes()
NASTY_TOKENS = [
    b"nan",
    b"-",
    b"{",
    b"}",
    b"1e999",
    b"JOINT",
    b"999999999999",
    b"",
    b"\x00",
    b"End",
    b"CHANNELS",
    b"-0",
    b"1.#QNAN",
    b"null",
    b"[",
    b"]",
    b",",
    b'"',
    b"MOTION",
    b"Frames:",
    b"\xff\xfe",
    b"9" * 400,
]


def _capture_seed() -> bytes:
    with tempfile.TemporaryDirectory() as tmp:
        path = write_capture(Path(tmp) / "c.jsonl", Performance(seed=0), timestamps(0.05, 60.0))
        return path.read_bytes()


CAPTURE_SEED = _capture_seed()


def _take_seeds() -> dict[str, bytes]:
    from motionconv_arkit.synthetic_takes import update_times, write_motcap, write_tmocap

    perf = Performance(seed=0, hips_still=True)
    with tempfile.TemporaryDirectory() as tmp:
        seeds = {}
        for version in ("1.3", "1.4"):
            write_motcap(Path(tmp) / "m.json", perf, 0.5, version=version)
            seeds[version] = (Path(tmp) / "m.json").read_bytes()
        write_tmocap(Path(tmp) / "t.tmocap", perf, update_times(0.1, start=perf.start))
        seeds["tmocap"] = (Path(tmp) / "t.tmocap").read_bytes()
        return seeds


TAKE_SEEDS = _take_seeds()

byte_edit = st.tuples(
    st.sampled_from(["delete", "duplicate", "replace", "truncate"]),
    st.floats(0, 1),
    st.integers(1, 64),
    st.integers(0, 255),
)
token_edit = st.tuples(
    st.sampled_from(["delete", "duplicate", "replace"]),
    st.floats(0, 1),
    st.sampled_from(NASTY_TOKENS),
)


def mutate(data: bytes, byte_edits, token_edits) -> bytes:
    for kind, where, length, value in byte_edits:
        at = int(where * len(data))
        if kind == "delete":
            data = data[:at] + data[at + length :]
        elif kind == "duplicate":
            data = data[:at] + data[at : at + length] + data[at:]
        elif kind == "replace" and data:
            at = min(at, len(data) - 1)
            data = data[:at] + bytes([value]) + data[at + 1 :]
        else:
            data = data[:at]
    tokens = data.split(b" ")
    for kind, where, token in token_edits:
        if not tokens:
            break
        at = min(int(where * len(tokens)), len(tokens) - 1)
        if kind == "delete":
            del tokens[at]
        elif kind == "duplicate":
            tokens.insert(at, tokens[at])
        else:
            tokens[at] = token
    return b" ".join(tokens)


def read_mutated(data: bytes, name: str, fmt: str, extra: dict[str, bytes] | None = None) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / name
        path.write_bytes(data)
        for other, content in (extra or {}).items():  # files beside it (a .gltf's .bin)
            (Path(tmp) / other).write_bytes(content)
        start = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                motion = motionconv.read(path, format=fmt)
            except MotionConvError:
                pass
            else:
                assert isinstance(motion, Motion)
        assert time.perf_counter() - start < 5


SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(st.lists(byte_edit, max_size=4), st.lists(token_edit, max_size=4))
def test_mutated_bvh_raises_only_motionconv_errors(byte_edits, token_edits):
    read_mutated(mutate(BVH_SEED, byte_edits, token_edits), "m.bvh", "bvh")


@SETTINGS
@given(st.lists(byte_edit, max_size=4), st.lists(token_edit, max_size=4))
def test_mutated_capture_raises_only_motionconv_errors(byte_edits, token_edits):
    read_mutated(mutate(CAPTURE_SEED, byte_edits, token_edits), "m.jsonl", "arkit")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(byte_edit, min_size=1, max_size=3))
def test_mutated_json_capture_raises_only_motionconv_errors(byte_edits):
    text = CAPTURE_SEED.decode().splitlines()
    container = ('{"header": ' + text[0] + ', "frames": [' + ",".join(text[1:]) + "]}").encode()
    read_mutated(mutate(container, byte_edits, []), "m.json", "arkit")


@SETTINGS
@given(st.sampled_from(["1.3", "1.4"]), st.lists(byte_edit, min_size=1, max_size=4))
def test_mutated_motcap_takes_raise_only_motionconv_errors(version, byte_edits):
    read_mutated(mutate(TAKE_SEEDS[version], byte_edits, []), "motcap.json", "arkit")


@SETTINGS
@given(st.lists(byte_edit, min_size=1, max_size=4))
def test_mutated_tmocap_takes_raise_only_motionconv_errors(byte_edits):
    read_mutated(mutate(TAKE_SEEDS["tmocap"], byte_edits, []), "take.tmocap", "arkit")


names = st.text(alphabet="abcXYZ019:._-左 ", min_size=1, max_size=10).filter(
    lambda s: s.strip() == s
)


@st.composite
def motions(draw) -> Motion:
    count = draw(st.integers(1, 7))
    joint_names = draw(st.lists(names, min_size=count, max_size=count, unique=True))
    parents = [-1] + [draw(st.integers(-1 if j == 0 else 0, j - 1)) for j in range(1, count)]
    parents[0] = -1
    seed = draw(st.integers(0, 2**31))
    rng = np.random.default_rng(seed)
    frames = draw(st.integers(1, 12))
    fps = draw(st.sampled_from([24.0, 25.0, 30.0, 30000 / 1001, 60.0, 120.0, 47.5]))
    rest_t = rng.uniform(-0.5, 0.5, size=(count, 3))
    rest_r = (
        rng.normal(size=(count, 4)) if draw(st.booleans()) else np.tile([0, 0, 0, 1.0], (count, 1))
    )
    rest_r /= np.linalg.norm(rest_r, axis=1, keepdims=True)
    q = rng.normal(size=(frames, count, 4))
    q /= np.linalg.norm(q, axis=2, keepdims=True)
    t = np.broadcast_to(rest_t, (frames, count, 3)).copy()
    t[:, 0] += rng.uniform(-2, 2, size=(frames, 3))
    skeleton = Skeleton(
        names=tuple(joint_names),
        parents=np.array(parents),
        rest_translations=rest_t,
        rest_rotations=rest_r,
    )
    return Motion(skeleton=skeleton, fps=fps, rotations=q, translations=t)


@pytest.mark.parametrize(
    "ext, options",
    [(".bvh", {"precision": 10}), (".bvh", {}), (".usda", {}), (".glb", {}), (".gltf", {})],
)
@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(motion=motions())
def test_random_motions_survive_every_writer_and_reader(ext, options, motion):
    if ext != ".bvh":
        require_module("pxr" if ext == ".usda" else "pygltflib")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"m{ext}"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            motionconv.write(motion, path, **options)
            back = motionconv.read(path, **({"units": "m"} if ext == ".bvh" else {}))
    assert back.fps == motion.fps
    # float32 in USD / glTF, 8 decimals in BVH: 1e-5 of the skeleton's size, or 2 um.
    assert_same_positions(motion, back, rel=1e-5, atol=2e-6, any_order=ext == ".bvh")


def _gltf_seed() -> tuple[dict, bytes]:
    import json

    motion = motionconv.read(CORPUS / "biovision-example-bvhio" / "example.bvh")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "seed.gltf"
        motionconv.write(motion, out)
        return json.loads(out.read_text()), (Path(tmp) / "seed.bin").read_bytes()


NASTY_VALUES = [
    None,
    -1,
    0,
    1,
    3,
    25,
    2**31,
    2**63,
    -(2**63),
    1.5,
    float("nan"),
    float("inf"),
    "x",
    "",
    [],
    [0],
    [1e308] * 16,
    {},
    True,
    "data:",
    "/etc/passwd",
    "../seed.bin",
]


GLTF_SEED = _gltf_seed() if __import__("importlib").util.find_spec("pygltflib") else ({}, b"")


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_structurally_mutated_gltf_raises_only_motionconv_errors(data):
    """Edits of the kinds that matter in glTF (indices, types, counts, node children and
    cycles, URIs, key times, our extras): only MotionConvError, quickly."""
    require_module("pygltflib")
    import copy
    import json

    doc, blob = GLTF_SEED
    doc = copy.deepcopy(doc)
    for _ in range(data.draw(st.integers(1, 4))):
        section = data.draw(
            st.sampled_from(
                ["accessors", "bufferViews", "buffers", "nodes", "animations", "skins", "extras"]
            )
        )
        items = doc.get(section)
        if section == "extras":
            doc["extras"] = {
                "motionconv": data.draw(
                    st.sampled_from(NASTY_VALUES + [{"fps": v} for v in NASTY_VALUES])
                )
            }
            continue
        if not items:
            continue
        item = items[data.draw(st.integers(0, len(items) - 1))]
        if section == "animations":
            part = data.draw(st.sampled_from(["channels", "samplers"]))
            if not item.get(part):
                continue
            item = item[part][data.draw(st.integers(0, len(item[part]) - 1))]
        keys = sorted(item) + ["children", "count", "type", "bufferView", "matrix"]
        key = data.draw(st.sampled_from(keys))
        if key == "children" and section == "nodes":
            item["children"] = data.draw(st.sampled_from([[0], [1], [items.index(item)], None]))
        else:
            item[key] = data.draw(st.sampled_from(NASTY_VALUES))
    read_mutated(json.dumps(doc).encode(), "m.gltf", "gltf", {"seed.bin": blob})
