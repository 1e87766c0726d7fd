"""SMPL's joints are found by role in every spelling estimators write them (issue 41):
the papers' L_Hip, smplx's left_hip (WHAM, GVHMR, TRAM), any case, and the official FBX's
m_avg_ prefix (run together, LeftFoot and LeftShoulder are Mixamo's ankle and collar, so
SMPL's are not read that way); a take whose legs are not found is grounded with a
warning."""

from __future__ import annotations

import numpy as np
import pytest

import motionconv
from motionconv.body.roles import match_roles
from motionconv.body.schemes import ROLES
from motionconv.model import Skeleton

SMPLX_BODY = [  # smplx's JOINT_NAMES, the first 22 (the body), and their parents
    ("pelvis", -1), ("left_hip", 0), ("right_hip", 0), ("spine1", 0), ("left_knee", 1),
    ("right_knee", 2), ("spine2", 3), ("left_ankle", 4), ("right_ankle", 5), ("spine3", 6),
    ("left_foot", 7), ("right_foot", 8), ("neck", 9), ("left_collar", 9),
    ("right_collar", 9), ("head", 12), ("left_shoulder", 13), ("right_shoulder", 14),
    ("left_elbow", 16), ("right_elbow", 17), ("left_wrist", 18), ("right_wrist", 19),
]  # fmt: skip


def skeleton(rename) -> Skeleton:
    names = [rename(n) for n, _ in SMPLX_BODY]
    parents = np.array([p for _, p in SMPLX_BODY])
    rest = np.zeros((len(names), 3))
    rest[1:, 1] = 0.1
    return Skeleton(
        names=names,
        parents=parents,
        rest_translations=rest,
        rest_rotations=np.tile([0.0, 0.0, 0.0, 1.0], (len(names), 1)),
    )


def _papers(name: str) -> str:
    """left_hip -> L_Hip, spine1 -> Spine1 (the SMPL paper's and AMASS's spelling)."""
    side, _, rest = name.partition("_")
    if side in ("left", "right") and rest:
        return f"{side[0].upper()}_{rest.capitalize()}"
    return name.capitalize()


SPELLINGS = {
    "smplx (WHAM, GVHMR)": lambda n: n,
    "upper case": lambda n: n.upper(),
    "the papers'": _papers,
    "the official FBX's": lambda n: "m_avg_" + _papers(n),
}


@pytest.mark.parametrize("spelling", sorted(SPELLINGS))
def test_every_role_of_an_smpl_body_is_found(spelling):
    sk = skeleton(SPELLINGS[spelling])
    roles = match_roles(sk).roles
    assert sorted(roles) == sorted(ROLES), sorted(set(ROLES) - set(roles))
    names = dict(SMPLX_BODY)
    index = {n: i for i, (n, _) in enumerate(SMPLX_BODY)}
    assert roles["leftUpperLeg"] == index["left_hip"] and names["left_hip"] == 0
    assert roles["rightFoot"] == index["right_ankle"]
    assert roles["leftToes"] == index["left_foot"]
    assert roles["leftUpperArm"] == index["left_shoulder"]


def test_grounding_a_take_without_legs_says_so():
    names = ["root", "arm", "hand"]
    sk = Skeleton(
        names=names,
        parents=np.array([-1, 0, 1]),
        rest_translations=np.array([[0, 1.0, 0], [0.2, 0, 0], [0.2, 0, 0]]),
        rest_rotations=np.tile([0.0, 0.0, 0.0, 1.0], (3, 1)),
    )
    motion = motionconv.Motion(
        skeleton=sk,
        fps=30.0,
        rotations=np.tile([0.0, 0.0, 0.0, 1.0], (10, 3, 1)),
        translations=np.tile(sk.rest_translations, (10, 1, 1)),
    )
    with pytest.warns(motionconv.MotionConvWarning, match="not grounded: no pair of legs"):
        out, report = motionconv.ground(motion, "monocular")
    assert report.skipped and out is motion
