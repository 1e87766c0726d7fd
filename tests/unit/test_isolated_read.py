"""A read in an isolated child process: what a reader returns, raises or warns comes back;
a child that crashes or hangs is one ReadError, never a crash of the caller."""

from __future__ import annotations

import os
import signal
import time
import warnings

import numpy as np
import pytest

from motionconv import Motion, MotionConvWarning, ReadError, Skeleton
from motionconv import rotations as rot
from motionconv.errors import warn
from motionconv.io.isolated import read_isolated

HERE = "tests.unit.test_isolated_read"


def one_joint(path, *, frames: int) -> Motion:
    warn("read in the child", path)
    skeleton = Skeleton(("root",), np.array([-1]), np.zeros((1, 3)), rot.identity_quaternions((1,)))
    return Motion(
        skeleton=skeleton,
        fps=30.0,
        rotations=rot.identity_quaternions((frames, 1)),
        translations=np.zeros((frames, 1, 3)),
    )


def refuses(path) -> Motion:
    raise ReadError(path, "not a take", line=7)


def crashes(path) -> Motion:
    os.kill(os.getpid(), signal.SIGSEGV)
    raise AssertionError("unreachable")


def hangs(path) -> Motion:
    time.sleep(60)
    raise AssertionError("unreachable")


def test_the_motion_and_the_warnings_come_back(tmp_path):
    path = tmp_path / "take.x"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        motion = read_isolated(f"{HERE}:one_joint", path, {"frames": 5})
    assert motion.frame_count == 5 and motion.skeleton.names == ("root",)
    assert [str(w.message) for w in caught if w.category is MotionConvWarning] == [
        f"{path}: read in the child"
    ]


def test_a_read_error_comes_back_with_its_line(tmp_path):
    with pytest.raises(ReadError, match="line 7: not a take") as caught:
        read_isolated(f"{HERE}:refuses", tmp_path / "take.x", {})
    assert caught.value.line == 7


@pytest.mark.parametrize("reader", ["crashes", "hangs"])
def test_a_crash_or_a_hang_is_one_read_error(tmp_path, reader):
    start = time.monotonic()
    with pytest.raises(ReadError, match="crashed here"):
        read_isolated(
            f"{HERE}:{reader}", tmp_path / "take.x", {}, crashed="crashed here", seconds=2
        )
    assert time.monotonic() - start < 10
