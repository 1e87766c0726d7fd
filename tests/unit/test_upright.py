"""A skeleton's up axis from its rest pose (its head above its feet), and grounding a take
that stands along another axis (issue 41: video2bvh writes Z-up, estimators any way)."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv
from motionconv.ground.upright import stood_up, up_axis

from ..monocular import monocular, studio
from ..support import CMU, read, world_positions


@pytest.fixture(scope="module")
def cmu() -> motionconv.Motion:
    return studio(read(CMU))


def test_a_y_up_take_stands_along_y(cmu):
    assert up_axis(cmu.skeleton) == "+Y"


def test_a_z_up_take_stands_along_z_and_is_stood_up(cmu):
    lying = motionconv.ops.convert_up_axis(cmu, "Y", "Z")
    assert up_axis(lying.skeleton) == "+Z"
    back = world_positions(stood_up(lying, "+Z"))
    assert np.abs(back - world_positions(cmu)).max() < 1e-9


def test_grounding_a_z_up_one_camera_take_grounds_it_along_its_own_up(cmu):
    take = monocular(cmu, 0)
    lying = motionconv.ops.convert_up_axis(take, "Y", "Z")
    upright, _ = motionconv.ground(take, "monocular")
    with pytest.warns(motionconv.MotionConvWarning, match=r"stands along \+Z"):
        turned, report = motionconv.ground(lying, "monocular")
    assert report.contacts > 10
    assert np.abs(world_positions(turned) - world_positions(upright)).max() < 1e-6


def test_a_figure_without_a_head_or_feet_says_nothing():
    names = ["root", "a", "b"]
    sk = motionconv.Skeleton(
        names=names,
        parents=np.array([-1, 0, 1]),
        rest_translations=np.array([[0, 0, 0], [0, 0, 1.0], [0, 0, 1.0]]),
        rest_rotations=np.tile([0.0, 0.0, 0.0, 1.0], (3, 1)),
    )
    assert up_axis(sk) is None
