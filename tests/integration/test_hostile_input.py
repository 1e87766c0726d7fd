"""Hostile input, every reader, through the CLI: exit 1, at most three lines naming the file
and where, no traceback, no output left behind; readable oddities read with a warning."""

from __future__ import annotations

import gzip
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import motionconv
from motionconv import MotionConvWarning
from motionconv.commands.main import main
from motionconv.io.plugins import registry
from motionconv_arkit.synthetic import Performance, timestamps, write_capture

from ..support import CORPUS, require_module

BASE_BVH = (CORPUS / "biovision-example-bvhio" / "example.bvh").read_text()
PNG = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\x00\x00\x00\x10" + bytes(range(256))


@pytest.fixture(scope="module")
def capture_lines(tmp_path_factory) -> list[str]:
    path = write_capture(
        tmp_path_factory.mktemp("hostile") / "c.jsonl", Performance(seed=0), timestamps(0.2, 60.0)
    )
    return path.read_text().splitlines()


def bvh_case(edit):
    return lambda lines: edit(BASE_BVH).encode()


def capture_case(edit):
    def make(lines):
        out = [json.loads(line) for line in lines]
        edit(out)
        return ("\n".join("null" if o is None else json.dumps(o) for o in out) + "\n").encode()

    return make


def _frame(i, fn):
    def edit(objs):
        fn(objs[i])

    return edit


BVH_CASES = {
    "truncated in the hierarchy": (bvh_case(lambda t: t[:400]), "missing|no MOTION section"),
    "truncated in the motion data": (bvh_case(lambda t: t[: len(t) - 100]), "ends inside frame"),
    "random bytes": (
        lambda _: bytes(np.random.default_rng(0).integers(0, 256, 3000, dtype=np.uint8)),
        "not a BVH file",
    ),
    "a PNG renamed .bvh": (lambda _: PNG, "not a BVH file"),
    "unbalanced braces": (bvh_case(lambda t: t.replace("}\nMOTION", "MOTION", 1)), "missing '}'"),
    "extra closing brace": (
        bvh_case(lambda t: t.replace("}\nMOTION", "}\n}\nMOTION", 1)),
        "unbalanced '}'",
    ),
    "OFFSET with two numbers": (
        bvh_case(lambda t: t.replace("OFFSET\t 0.00\t 5.21\t 0.00", "OFFSET 0.00 5.21")),
        "OFFSET expects 3 numbers, got 2",
    ),
    "a CHANNELS count that lies": (
        bvh_case(
            lambda t: t.replace(
                "CHANNELS 3 Zrotation Xrotation Yrotation\n\t\tJOINT Neck",
                "CHANNELS 4 Zrotation Xrotation Yrotation\n\t\tJOINT Neck",
                1,
            )
        ),
        "CHANNELS declares 4 channels but lists 3",
    ),
    "a bad number": (
        bvh_case(lambda t: t.replace(" 13.09", " 13,09", 1)),
        "expected a number, got '13,09'",
    ),
    "no MOTION section": (bvh_case(lambda t: t.split("MOTION")[0]), "no MOTION section"),
    "negative frame time": (
        bvh_case(lambda t: t.replace("Frame Time: 0.033333", "Frame Time: -0.03")),
        "Frame Time must be positive",
    ),
    "zero frame time": (
        bvh_case(lambda t: t.replace("Frame Time: 0.033333", "Frame Time: 0")),
        "Frame Time must be positive",
    ),
    "an empty file": (lambda _: b"", "empty file"),
    "only white space": (lambda _: b"  \n\n\t\n", "empty file"),
}

ARKIT_CASES = {
    "the wrong format": (
        capture_case(lambda o: o[0].update(format="something-else")),
        "format must be 'arkit-body-capture'",
    ),
    "version 99": (capture_case(lambda o: o[0].update(version=99)), "version 99 is newer"),
    "missing anchor_transform": (
        capture_case(_frame(2, lambda f: f.pop("anchor_transform"))),
        "without 'anchor_transform'",
    ),
    "missing timestamp": (
        capture_case(_frame(3, lambda f: f.pop("timestamp"))),
        "without 'timestamp'",
    ),
    "matrices with 15 numbers": (
        capture_case(_frame(2, lambda f: f["joint_model_transforms"][5].pop())),
        "91 matrices of 16 numbers",
    ),
    "90 joints instead of 91": (
        capture_case(_frame(2, lambda f: f["joint_model_transforms"].pop())),
        "91 matrices of 16 numbers",
    ),
    "string timestamps": (
        capture_case(_frame(2, lambda f: f.update(timestamp="1000.1"))),
        "timestamp must be a number",
    ),
    "timestamps that go backwards": (
        capture_case(_frame(4, lambda f: f.update(timestamp=1.0))),
        "does not increase",
    ),
    "an empty file": (lambda _: b"", "empty file"),
    "random bytes": (
        lambda _: (
            b'{"format": "arkit-body-capture", "version": 1}\n'
            + bytes(np.random.default_rng(1).integers(0, 256, 2000, dtype=np.uint8))
        ),
        "not UTF-8|not valid JSON|incomplete|holds no frames",
    ),
    "a header that is not an object": (lambda _: b"[1, 2, 3]\n", "no header|not an ARKit"),
}


def run_cli(tmp_path: Path, data: bytes, name: str, capsys, *extra: str) -> tuple[int, list]:
    src = tmp_path / name
    src.write_bytes(data)
    out = tmp_path / "out.bvh"
    start = time.perf_counter()
    code = main(["convert", str(src), str(out), *extra])
    assert time.perf_counter() - start < 10
    err = [ln for ln in capsys.readouterr().err.splitlines() if "warning" not in ln]
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    return code, err


@pytest.mark.parametrize("case", list(BVH_CASES), ids=list(BVH_CASES))
def test_bvh_hostile_input(tmp_path, capsys, case):
    make, message = BVH_CASES[case]
    code, err = run_cli(tmp_path, make(None), "bad.bvh", capsys)
    assert code == 1 and 1 <= len(err) <= 3, err
    assert str(tmp_path / "bad.bvh") in err[0] and "Traceback" not in "\n".join(err)
    assert any(word in err[0] for word in message.split("|")), err[0]


@pytest.mark.parametrize("case", list(ARKIT_CASES), ids=list(ARKIT_CASES))
def test_arkit_hostile_input(tmp_path, capsys, capture_lines, case):
    make, message = ARKIT_CASES[case]
    code, err = run_cli(tmp_path, make(capture_lines), "bad.jsonl", capsys, "--from", "arkit")
    assert code == 1 and 1 <= len(err) <= 3, err
    assert str(tmp_path / "bad.jsonl") in err[0] and "Traceback" not in "\n".join(err)
    assert any(word in err[0] for word in message.split("|")), err[0]


def test_gz_that_is_not_gzip(tmp_path, capsys, capture_lines):
    code, err = run_cli(tmp_path, "\n".join(capture_lines).encode(), "bad.jsonl.gz", capsys)
    assert code == 1 and "not gzip-compressed" in err[0]


@pytest.mark.parametrize("ext", [".usda", ".usdc", ".usdz", ".glb", ".gltf"])
@pytest.mark.parametrize("kind", ["empty", "random", "png", "truncated"])
def test_usd_and_gltf_hostile_input(tmp_path, capsys, ext, kind, corpus):
    require_module("pxr")
    require_module("pygltflib")
    if kind == "empty":
        data = b""
    elif kind == "random":
        data = bytes(np.random.default_rng(2).integers(0, 256, 4000, dtype=np.uint8))
    elif kind == "png":
        data = PNG
    else:
        good = tmp_path / f"good{ext}"
        motionconv.write(
            motionconv.read(corpus / "bvh_anim-rust" / "test_simple.bvh"),
            good,
            **({"embed": True} if ext == ".gltf" else {}),
        )
        data = good.read_bytes()[: good.stat().st_size // 2]
        good.unlink()
    code, err = run_cli(tmp_path, data, f"bad{ext}", capsys)
    assert code == 1 and 1 <= len(err) <= 3, err
    assert str(tmp_path / f"bad{ext}") in err[0] and "Traceback" not in "\n".join(err)


# -- readable oddities ------------------------------------------------------------------


def test_a_skeleton_nested_5000_joints_deep(tmp_path):
    depth = 5000
    lines = [
        "HIERARCHY",
        "ROOT j0",
        "{",
        "OFFSET 0 0 0",
        "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
    ]
    for i in range(1, depth):
        lines += [f"JOINT j{i}", "{", "OFFSET 0 0.01 0", "CHANNELS 3 Zrotation Xrotation Yrotation"]
    lines += ["End Site", "{", "OFFSET 0 0.01 0", "}"] + ["}"] * depth
    row = " ".join(["0"] * (6 + 3 * (depth - 1)))
    lines += ["MOTION", "Frames: 2", "Frame Time: 0.04", row, row]
    path = tmp_path / "deep.bvh"
    path.write_text("\n".join(lines) + "\n")
    start = time.perf_counter()
    motion = motionconv.read(path, units="m")
    assert motion.skeleton.joint_count == depth
    pos, _ = motionconv.ops.forward_kinematics(motion)
    assert abs(pos[0, -1, 1] - 0.01 * (depth - 1)) < 1e-9
    motionconv.write(motion, tmp_path / "deep_out.bvh")
    assert motionconv.read(tmp_path / "deep_out.bvh", units="m").skeleton.joint_count == depth
    assert time.perf_counter() - start < 20


def test_a_null_frame_line_is_skipped_with_a_warning(tmp_path, capture_lines):
    lines = list(capture_lines)
    lines.insert(3, "null")
    path = tmp_path / "n.jsonl"
    path.write_text("\n".join(lines) + "\n")
    with pytest.warns(MotionConvWarning, match="null frame line"):
        motion = motionconv.read(path)
    assert motion.frame_count == len(capture_lines) - 1


def test_a_truncated_gzip_capture_keeps_complete_frames(tmp_path, capture_lines):
    data = gzip.compress(("\n".join(capture_lines) + "\n").encode())
    path = tmp_path / "t.jsonl.gz"
    path.write_bytes(data[: int(len(data) * 0.8)])
    with pytest.warns(MotionConvWarning, match="ends early"):
        assert motionconv.read(path).frame_count >= 1


def test_library_errors_are_the_documented_subclasses(tmp_path):
    bad = tmp_path / "x.bvh"
    bad.write_text("HIERARCHY\nROOT a\n{\nOFFSET 0 0\n}\n")
    with pytest.raises(motionconv.ReadError) as info:
        motionconv.read(bad)
    assert info.value.path == str(bad) and info.value.line == 4
    with pytest.raises(motionconv.UnknownFormatError, match="known formats"):
        motionconv.write(
            motionconv.read(CORPUS / "bvh_anim-rust" / "test_simple.bvh"), tmp_path / "x.nope"
        )
    with pytest.raises(motionconv.WriteError, match="does not exist"):
        motionconv.write(
            motionconv.read(CORPUS / "bvh_anim-rust" / "test_simple.bvh"),
            tmp_path / "missing" / "x.bvh",
        )


def test_no_sys_exit_from_the_library(tmp_path):
    code = (
        "import motionconv, sys\n"
        "try:\n    motionconv.read(sys.argv[1])\n"
        "except motionconv.MotionConvError as e:\n    print('caught', type(e).__name__)\n"
    )
    bad = tmp_path / "bad.bvh"
    bad.write_bytes(PNG)
    out = subprocess.run([sys.executable, "-c", code, str(bad)], capture_output=True, text=True)
    assert out.stdout.strip() == "caught ReadError"


def test_a_bvh_declaring_more_than_memory_holds_is_one_line(tmp_path, capsys):
    # 30,018 joints without channels over 100,002 frames: a 2.4 MB file whose motion would
    # need about 150 GiB. It is refused before anything that size is asked for.
    joints, frames = 30018, 100002
    lines = ["HIERARCHY", "ROOT r", "{", "OFFSET 0 0 0"]
    lines += ["CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    lines += [f"JOINT j{j}\n{{\nOFFSET 0 1 0\nCHANNELS 0\n}}" for j in range(joints - 1)]
    lines += ["}", "MOTION", f"Frames: {frames}", "Frame Time: 0.01"]
    src = tmp_path / "huge.bvh"
    src.write_text("\n".join(lines) + "\n" + "0 0 0 0 0 0\n" * frames)
    out = tmp_path / "out.glb"
    assert main(["convert", str(src), str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(src) in err[0] and "GiB" in err[0]
    assert "MemoryError" not in err[0] and not out.exists()


def test_a_reader_running_out_of_memory_is_one_line_naming_the_file(tmp_path, capsys):
    def greedy(path, **options):
        raise MemoryError

    spec = motionconv.FormatSpec(name="greedy", extensions=(".greedy",), reader=greedy)
    registry().register(spec)
    src = tmp_path / "take.greedy"
    src.write_bytes(b"\0" * 64)
    with pytest.raises(motionconv.ReadError, match="does not fit in memory"):
        motionconv.read(src)
    assert main(["info", str(src)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"motionconv: error: {src}: does not fit in memory (is the file damaged?)"]
