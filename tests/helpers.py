"""Helpers the tests share: world positions, a write-then-read round trip."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import motionconv
from motionconv import ops
from motionconv.model import Motion


def world_positions(motion: Motion) -> np.ndarray:
    return ops.forward_kinematics(motion)[0]


def roundtrip(motion: Motion, path: Path, **write_options) -> Motion:
    """Write ``motion`` to ``path`` (format from its extension) and read it back."""
    motionconv.write(motion, path, **write_options)
    return motionconv.read(path)


def assert_same_positions(
    a: Motion, b: Motion, rel: float = 1e-6, atol: float = 0.0, any_order: bool = False
) -> None:
    """Same joint names, frame count and world positions within rel x skeleton height
    (or ``atol`` metres, whichever is larger). ``any_order``: the same names, matched by
    name (BVH lists joints depth-first, whatever order the model had)."""
    if any_order:
        assert sorted(a.skeleton.names) == sorted(b.skeleton.names)
        order = [b.skeleton.index(n) for n in a.skeleton.names]
    else:
        assert a.skeleton.names == b.skeleton.names
        order = list(range(b.skeleton.joint_count))
    assert a.frame_count == b.frame_count
    if not a.frame_count:
        return
    height = ops.skeleton_height(a.skeleton)
    err = np.abs(world_positions(a) - world_positions(b)[:, order]).max()
    assert err <= max(rel * height, atol), (
        f"max position error {err:.3g} m > {rel} x height {height:.3g}"
    )


def with_growing_scales(motion: Motion) -> Motion:
    """``motion`` with every joint's scale growing from 1 to 1.5 over the take."""
    frames, joints = motion.frame_count, motion.skeleton.joint_count
    grow = np.linspace(1.0, 1.5, frames)[:, None, None] * np.ones((frames, joints, 3))
    return motion.replace(scales=grow)


def assert_read_error(path: Path, content: str | bytes, match: str | None = None) -> None:
    """Writing ``content`` to ``path`` makes a file that reads as a ReadError (``match``)."""
    import pytest

    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    with pytest.raises(motionconv.ReadError, match=match):
        motionconv.read(path)
