"""Where a leaf joint ends, for formats that must say (a BVH End Site) when the skeleton
does not: a skeleton read from SMPL parameters or joint positions has none.

A foot's last joint (its toes, or the ball: SMPL's L_Foot) ends at the toe tip: TOE_TIP of
the foot's length ahead of it along the floor, at its own height, so the foot's lowest
point is its sole, not a point under it. (Repeating the ankle-to-ball bone, as a leaf with
no length of its own otherwise does, points down and forward and put SMPL's End Sites
about 6 cm under the sole.) Any other leaf repeats its own bone, and a leaf of no length
ends where it is.
"""

from __future__ import annotations

import numpy as np

from ..body.roles import SIDES, match_roles
from ..model import Skeleton, ops
from ..model import rotations as rot

TOE_TIP = 0.4  # of the ankle-to-ball length across the floor: the toes beyond the ball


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
        if foot is None or toes is None or toes not in out:
            continue
        ahead = (pos_w[toes] - pos_w[foot]) * (1.0, 0.0, 1.0)
        length = float(np.linalg.norm(ahead))
        if length < 1e-9:
            continue
        world = ahead * TOE_TIP
        out[toes] = rot.quat_apply(rot.quat_conjugate(rot_w[toes]), world)
    return out
