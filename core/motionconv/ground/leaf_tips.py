"""Where a leaf joint ends, for formats that must say (a BVH End Site) when the skeleton
does not: a skeleton read from SMPL parameters or joint positions has none.

A foot's last joint (its toes, or the ball: SMPL's L_Foot) ends at the toe tip: TOE_TIP of
the foot's length ahead of it along the floor, at its own height, so the foot's lowest
point is its sole, not a point under it. (Repeating the ankle-to-ball bone, as a leaf with
no length of its own otherwise does, points down and forward and put SMPL's End Sites
about 6 cm under the sole.) A foot that is itself a leaf (a video estimator's ankle:
Human3.6M has no toes) ends at an adult's toes: FOOT ahead of the ankle the way the figure
faces and below it, in proportion to the leg, so that it stands on its sole. Any other leaf
repeats its own bone, and a leaf of no length ends where it is.
"""

from __future__ import annotations

import numpy as np

from ..body.roles import SIDES, match_roles
from ..model import Skeleton, ops
from ..model import rotations as rot

TOE_TIP = 0.4  # of the ankle-to-ball length across the floor: the toes beyond the ball
FOOT = (0.15, 0.075)  # of the hip-to-ankle length: an adult's toes ahead of and below the ankle


def leaf_tips(skeleton: Skeleton, declared: dict[str, str] | None = None) -> dict[int, np.ndarray]:
    """joint -> (3,) the local offset of the End Site of every leaf joint that has none."""
    has_child = np.zeros(skeleton.joint_count, dtype=bool)
    has_child[skeleton.parents[skeleton.parents >= 0]] = True
    has_child[skeleton.tip_parents] = True
    out = {int(j): skeleton.rest_translations[j].copy() for j in np.flatnonzero(~has_child)}
    if not out:
        return out
    roles = match_roles(skeleton, declared).roles
    rot_w, pos_w = ops.rest_world(skeleton)
    for side in SIDES:
        foot, toes = roles.get(f"{side}Foot"), roles.get(f"{side}Toes")
        if foot is not None and foot in out and toes is None:
            out[foot] = _toes_of_a_bare_ankle(skeleton, roles, side, foot, rot_w, pos_w)
            continue
        if foot is None or toes is None or toes not in out:
            continue
        ahead = (pos_w[toes] - pos_w[foot]) * (1.0, 0.0, 1.0)
        length = float(np.linalg.norm(ahead))
        if length < 1e-9:
            continue
        world = ahead * TOE_TIP
        out[toes] = rot.quat_apply(rot.quat_conjugate(rot_w[toes]), world)
    return out


def _toes_of_a_bare_ankle(skeleton, roles, side: str, foot: int, rot_w, pos_w) -> np.ndarray:
    """The local offset of a leaf ankle's End Site: where an adult's toes are (FOOT)."""
    hip = roles.get(f"{side}UpperLeg")
    left, right = roles.get("leftUpperLeg"), roles.get("rightUpperLeg")
    if hip is None or left is None or right is None:
        return skeleton.rest_translations[foot].copy()
    across = (pos_w[left] - pos_w[right]) * (1.0, 0.0, 1.0)
    forward = np.cross(across, (0.0, 1.0, 0.0))
    size = float(np.linalg.norm(forward))
    leg = float(np.linalg.norm(pos_w[foot] - pos_w[hip]))
    if size < 1e-9 or leg < 1e-9:
        return skeleton.rest_translations[foot].copy()
    world = forward / size * FOOT[0] * leg - np.array([0.0, FOOT[1] * leg, 0.0])
    return rot.quat_apply(rot.quat_conjugate(rot_w[foot]), world)
