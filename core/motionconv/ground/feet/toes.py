"""Toes bend at the floor instead of passing through it.

Two rigs' feet differ in length and shape: where a source's heel comes up and it stands
on its toe tips, a longer target foot (or one whose toes the source does not move) would
push its toe tips below the floor. The toes joint then bends up, about the line across the
foot, just far enough for its lowest point to stay on the floor, never past level.
Arrays over all frames.
"""

from __future__ import annotations

import numpy as np

from ...body.pose import WorldPose, place
from ...model import Skeleton, ops
from ...model import rotations as rot
from . import geometry as feet


def toe_joint(skeleton: Skeleton, foot: int, paired: int | None) -> int | None:
    """The target's toes joint: the paired one, else the foot's child toward the foot's
    farthest point ahead (None when that point hangs from the foot itself)."""
    if paired is not None:
        return paired
    far, _, owners = feet.farthest_ahead(skeleton, foot)
    owner = int(owners[far])
    if owner == foot:
        return None
    return next(j for j in skeleton.ancestors(owner) if int(skeleton.parents[j]) == foot)


def keep_above(skeleton: Skeleton, foot: int, toes: int, floor: float, posed: WorldPose):
    """``posed`` with ``toes`` bent up where a point under it (a joint or an end site) is
    below ``floor``; the toes join the pose if nothing drove them."""
    r0, p0 = ops.rest_world(skeleton)
    if toes not in posed.rot:
        rest = rot.quat_multiply(rot.quat_conjugate(r0[foot]), r0[toes])
        posed = posed.with_rotations({toes: rot.quat_multiply(posed.rot[foot], rest)})
    base = place(skeleton, toes, posed.rot[foot], posed.pos[foot])
    points, _ = feet.rest_points(skeleton, toes)
    offsets = rot.quat_apply(rot.quat_conjugate(r0[toes]), points - p0[toes])
    offsets = offsets[np.linalg.norm(offsets, axis=1) > 1e-9]
    if not len(offsets):
        return posed
    reach = rot.quat_apply(posed.rot[toes][:, None], offsets[None])  # (F, P, 3)
    low = np.argmin(reach[..., 1], axis=1)
    v = reach[np.arange(len(low)), low]
    length = np.linalg.norm(v, axis=-1)
    now = np.arcsin(np.clip(v[:, 1] / length, -1.0, 1.0))
    need = np.arcsin(np.clip((floor - base[:, 1]) / length, -1.0, 0.0))  # never past level
    angle = np.maximum(need - now, 0.0)
    if not angle.any():
        return posed
    turn = rot.axis_angle_to_quat(rot.unit(np.cross(v, feet.UP)), angle)
    under = ops.subtree_mask(skeleton, [toes])
    return posed.turned([j for j in posed.rot if under[j]], turn)
