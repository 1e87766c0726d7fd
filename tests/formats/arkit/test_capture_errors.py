"""Bad captures get one clear error naming the file and the line or field."""

from __future__ import annotations

import json

import pytest

import motionconv
from motionconv import ReadError
from motionconv.commands.main import main
from motionconv_arkit.synthetic import Performance, timestamps, write_capture
from motionconv_arkit.synthetic import main as make_capture

from ...support import ROOT


@pytest.fixture(scope="module")
def lines(tmp_path_factory):
    path = write_capture(
        tmp_path_factory.mktemp("cap") / "ok.jsonl", Performance(seed=0), timestamps(0.2, 60.0)
    )
    return path.read_text().splitlines()


def edited(tmp_path, lines, edit_header=None, edit_frame=None, frame=2):
    out = list(lines)
    if edit_header:
        header = json.loads(out[0])
        edit_header(header)
        out[0] = json.dumps(header)
    if edit_frame:
        data = json.loads(out[frame])
        edit_frame(data)
        out[frame] = json.dumps(data)
    path = tmp_path / "bad.jsonl"
    path.write_text("\n".join(out) + "\n")
    return path


CASES = [
    ("version 2", dict(edit_header=lambda h: h.update(version=2)), r"line 1.*version 2 is newer"),
    (
        "wrong format",
        dict(edit_header=lambda h: h.update(format="arkit-face")),
        "format must be 'arkit-body-capture'",
    ),
    (
        "missing timestamp",
        dict(edit_frame=lambda f: f.pop("timestamp")),
        r"line 3.*without 'timestamp'",
    ),
    (
        "string timestamp",
        dict(edit_frame=lambda f: f.update(timestamp="1000.5")),
        r"line 3.*timestamp must be a number",
    ),
    (
        "15-number matrix",
        dict(edit_frame=lambda f: f["anchor_transform"].pop()),
        r"line 3.*anchor_transform must be 16 numbers",
    ),
    (
        "90 joints",
        dict(edit_frame=lambda f: f["joint_model_transforms"].pop()),
        r"line 3.*91 matrices of 16 numbers",
    ),
    (
        "no transforms",
        dict(edit_frame=lambda f: f.pop("joint_model_transforms")),
        r"line 3.*needs 'joint_model_transforms' or 'joint_local_transforms'",
    ),
    (
        "backwards",
        dict(edit_frame=lambda f: f.update(timestamp=999.0)),
        r"line 3.*timestamp 999.0 does not increase",
    ),
]


@pytest.mark.parametrize("label, edit, message", CASES, ids=[c[0] for c in CASES])
def test_bad_capture_is_a_read_error(tmp_path, lines, label, edit, message):
    path = edited(tmp_path, lines, **edit)
    with pytest.raises(ReadError, match=message):
        motionconv.read(path, format="arkit")


@pytest.mark.parametrize("label, edit, message", CASES[:4], ids=[c[0] for c in CASES[:4]])
def test_cli_says_one_line_and_writes_nothing(tmp_path, lines, capsys, label, edit, message):
    path = edited(tmp_path, lines, **edit)
    out = tmp_path / "out.bvh"
    assert main(["convert", str(path), str(out), "--from", "arkit"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0]
    assert not out.exists()


def test_bad_line_in_the_middle_is_an_error_not_a_truncation(tmp_path, lines):
    out = list(lines)
    out[2] = out[2][: len(out[2]) // 2]
    path = tmp_path / "mid.jsonl"
    path.write_text("\n".join(out) + "\n")
    with pytest.raises(ReadError, match=r"line 3: not valid JSON"):
        motionconv.read(path)


def test_gz_that_is_not_gzip_and_empty_files(tmp_path, lines):
    fake = tmp_path / "fake.jsonl.gz"
    fake.write_text("\n".join(lines))
    with pytest.raises(ReadError, match="not gzip-compressed"):
        motionconv.read(fake, format="arkit")
    empty = tmp_path / "empty.jsonl"
    empty.write_text("")
    with pytest.raises(ReadError, match="empty file"):
        motionconv.read(empty, format="arkit")


def test_all_frames_untracked_is_an_error(tmp_path):
    path = write_capture(
        tmp_path / "lost.jsonl", Performance(), timestamps(0.2, 60.0), untracked=(0.0, 10.0)
    )
    with pytest.raises(ReadError, match="no frame is tracked"):
        motionconv.read(path)


def test_the_example_capture_is_made_by_the_generator(tmp_path):
    example = ROOT / "examples" / "walk_turn.jsonl"
    out = tmp_path / "walk_turn.jsonl"
    assert make_capture([str(out), "--seconds", "3"]) == 0
    assert out.read_bytes() == example.read_bytes()


def test_the_standard_library_json_fallback_reads_the_same(tmp_path, monkeypatch, lines):
    import json as stdlib_json

    from motionconv_arkit import json_stream

    path = tmp_path / "cap.jsonl"
    path.write_text("\n".join(lines) + "\n")
    fast = motionconv.read(path, origin="world")
    monkeypatch.setattr(json_stream, "loads", stdlib_json.loads)
    monkeypatch.setattr(json_stream, "DECODE_ERRORS", (stdlib_json.JSONDecodeError, ValueError))
    slow = motionconv.read(path, origin="world")
    assert slow.frame_count == fast.frame_count
    assert abs(slow.rotations - fast.rotations).max() == 0


@pytest.mark.parametrize("first", ["null", "padded"])
def test_frame_count_estimate_from_the_first_line_never_loses_frames(tmp_path, first):
    # The reader sizes its arrays from the first frame line: a far too short one (a null
    # frame) or a far too long one (an extra field) must not change what is read.
    path = write_capture(tmp_path / "long.jsonl", Performance(seed=1), timestamps(10.0, 60.0))
    lines = path.read_text().splitlines()
    expected = motionconv.read(path, origin="world")
    if first == "null":
        lines.insert(1, "null")
    else:
        data = json.loads(lines[1])
        data["note"] = "x" * 200_000  # the estimate comes out near 40 frames
        lines[1] = json.dumps(data)
    path.write_text("\n".join(lines) + "\n")
    if first == "null":
        with pytest.warns(motionconv.MotionConvWarning, match="null"):
            got = motionconv.read(path, origin="world")
    else:
        got = motionconv.read(path, origin="world")
    assert got.frame_count == expected.frame_count == 601
    assert abs(got.rotations - expected.rotations).max() == 0
    assert abs(got.translations - expected.translations).max() == 0


def test_numbers_beyond_float32_make_a_reported_gap(tmp_path, lines, recwarn):
    # Device matrices are float32: a number beyond its range (or nan) cannot be a pose.
    path = edited(
        tmp_path,
        lines,
        edit_frame=lambda f: f["joint_model_transforms"][5].__setitem__(0, 1e39),
        frame=3,
    )
    motion = motionconv.read(path, origin="world")
    messages = [str(w.message) for w in recwarn]
    assert not any("overflow" in m for m in messages)  # no raw numpy warning
    assert any(
        "line 4: 1 frame(s) hold numbers that are not finite or beyond float32" in m
        for m in messages
    )
    assert not any("not tracked" in m for m in messages)
    assert motion.frame_count == len(lines) - 1  # the gap is interpolated, frames kept
