"""The example capture looks like a person walking: what a new user opens first."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv
from motionconv import ops

from ...support import ROOT

EXAMPLE = ROOT / "examples" / "walk_turn.jsonl"


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    out = tmp_path_factory.mktemp("example") / "walk_turn.bvh"
    motionconv.convert(EXAMPLE, out)  # what the README's main command makes
    motion = motionconv.read(out)
    pos = ops.forward_kinematics(motion)[0]
    return motion, {n: pos[:, motion.skeleton.index(n)] for n in motion.skeleton.names}


def forward_of(p: dict, name: str) -> np.ndarray:
    """How far ``name`` is ahead of the hips, along the direction the body faces."""
    left, right = p["left_upLeg_joint"], p["right_upLeg_joint"]
    across = left - right
    facing = np.cross(across, np.array([0.0, 1.0, 0.0]))  # left x up = forward... signless
    facing /= np.linalg.norm(facing, axis=1, keepdims=True)
    return np.einsum("fi,fi->f", p[name] - p["hips_joint"], facing)


def test_the_torso_stays_upright(walk):
    _, p = walk
    spine = p["spine_7_joint"] - p["hips_joint"]
    tilt = np.degrees(np.arccos(spine[:, 1] / np.linalg.norm(spine, axis=1)))
    assert tilt.max() < 12.0


def test_the_legs_alternate_and_the_arms_swing_against_them(walk):
    _, p = walk
    left, right = forward_of(p, "left_foot_joint"), forward_of(p, "right_foot_joint")
    assert np.corrcoef(left, right)[0, 1] < -0.8
    assert np.ptp(left) > 0.3  # real steps
    arm = forward_of(p, "left_hand_joint")
    assert np.corrcoef(arm, left)[0, 1] < -0.5  # the left arm swings with the right leg


def test_the_feet_reach_the_floor_and_the_arms_hang(walk):
    _, p = walk
    lowest = np.minimum(p["left_foot_joint"][:, 1], p["right_foot_joint"][:, 1])
    assert lowest.min() > -0.005  # nothing under the floor
    assert np.mean(lowest < 0.15) > 0.95  # an ankle near the floor (the toes on it) each step
    for side in ("left", "right"):
        assert np.all(p[f"{side}_hand_joint"][:, 1] < p[f"{side}_shoulder_1_joint"][:, 1] - 0.3)


def test_the_readme_shows_the_examples_preview():
    text = (ROOT / "README.md").read_text()
    assert "![" in text and "docs/walk_turn.png" in text
    assert (ROOT / "docs" / "walk_turn.png").stat().st_size > 10_000
