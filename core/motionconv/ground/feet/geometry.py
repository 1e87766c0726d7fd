"""The feet of a rig, as the retarget sees them: which way each foot points when it
stands, the points it stands on, and its ball.

A foot carries the source foot's turn from standing flat, not its bone's direction: rigs
put the ankle at different heights in the foot (Mixamo's 10 cm above the sole, CMU's 2.5),
so a flat source foot whose bone direction a target copied would stand on its toes. The
alignment of a foot (and the toes under it) is therefore a turn about the vertical only,
from the target's rest foot onto the source's. The target's rest foot is taken to stand
flat; the source's may not, and how it stands is learnt from the take (``stance``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...body.pose import WorldPose
from ...model import Skeleton, ops
from ...model import rotations as rot

UP = np.array([0.0, 1.0, 0.0])


def rest_points(skeleton: Skeleton, joint: int) -> tuple[np.ndarray, np.ndarray]:
    """The rest world positions (P, 3) of ``joint``, every joint under it and their end
    sites, and for each the joint it hangs from (itself, for a joint)."""
    r0, p0 = ops.rest_world(skeleton)
    inside = ops.subtree_mask(skeleton, [joint])
    joints = np.flatnonzero(inside)
    tips = np.flatnonzero(inside[skeleton.tip_parents])
    owners = skeleton.tip_parents[tips]
    ends = p0[owners] + rot.quat_apply(r0[owners], skeleton.tip_offsets[tips])
    return np.concatenate([p0[joints], ends]), np.concatenate([joints, owners])


def farthest_ahead(skeleton: Skeleton, foot: int) -> tuple[int, np.ndarray, np.ndarray]:
    """Which of the foot's rest points (``rest_points``: returned too, with their owners)
    lies farthest from the ankle across the floor: the tip of the foot."""
    points, owners = rest_points(skeleton, foot)
    across = (points - ops.rest_world(skeleton)[1][foot])[:, [0, 2]]
    return int(np.argmax(np.linalg.norm(across, axis=1))), points, owners


def forward(skeleton: Skeleton, foot: int) -> np.ndarray | None:
    """The horizontal way the foot points in the rest pose (toward its farthest point),
    or None for a foot with nothing ahead of its ankle."""
    far, points, _ = farthest_ahead(skeleton, foot)
    ahead = points[far] - ops.rest_world(skeleton)[1][foot]
    ahead[1] = 0.0
    length = float(np.linalg.norm(ahead))
    if length <= 1e-4 * max(ops.skeleton_height(skeleton), 1e-9):
        return None
    return ahead / length


def shape(skeleton: Skeleton, foot: int) -> np.ndarray:
    """A foot's rest shape, heading left out: how far its ankle sits above its lowest
    point, and how far ahead of the ankle, and how far below it, its farthest point is."""
    far, points, _ = farthest_ahead(skeleton, foot)
    rel = points - ops.rest_world(skeleton)[1][foot]
    return np.array([-rel[:, 1].min(), np.linalg.norm(rel[far, [0, 2]]), -rel[far, 1]])


def same_shape(source: Skeleton, s_foot: int, target: Skeleton, t_foot: int, scale: float) -> bool:
    """Whether the target's rest foot is the source's, scaled (a copy of the rig): then it
    rests as the source's does, flat or not."""
    want, got = scale * shape(source, s_foot), shape(target, t_foot)
    return bool(np.abs(got - want).max() <= 0.02 * max(float(np.abs(got).max()), 1e-9))


def yaw_between(target_forward: np.ndarray, source_forward: np.ndarray) -> np.ndarray:
    """The turn about +Y taking one horizontal direction onto the other."""
    angle = np.arctan2(
        np.dot(UP, np.cross(target_forward, source_forward)), np.dot(target_forward, source_forward)
    )
    return rot.axis_angle_to_quat(UP, np.asarray(angle))


def standing_turn(
    target: Skeleton, t_foot: int, source: Skeleton, s_foot: int, fallback: np.ndarray
) -> np.ndarray:
    """A paired foot's alignment: the turn about the vertical from the target's rest foot
    onto the source's (both stand flat), so a flat foot stays flat; ``fallback`` (the bone
    rule's) for a foot that points nowhere ahead."""
    ahead_t, ahead_s = forward(target, t_foot), forward(source, s_foot)
    if ahead_t is None or ahead_s is None:
        return fallback
    return yaw_between(ahead_t, ahead_s)


@dataclass
class FootPoints:
    """A foot's points in the frames of the driven joints they move with: ``anchors``
    (P,) target joints (the foot, or a driven toe joint), ``offsets`` (P, 3) in each
    anchor's frame; ``ball``: the index of the ball of the foot among them. The first
    point is the foot joint itself (the ankle)."""

    foot: int
    anchors: np.ndarray
    offsets: np.ndarray
    ball: int


def foot_points(skeleton: Skeleton, foot: int, toes: int | None, driven: set[int]) -> FootPoints:
    """The foot's joints and end sites, each carried by its nearest driven joint at or
    above it (joints nobody drives keep their rest under it). The ball is the toes joint,
    else the point farthest ahead of the ankle."""
    r0, p0 = ops.rest_world(skeleton)
    far, points, owners = farthest_ahead(skeleton, foot)
    anchors = np.array(
        [next(a for a in skeleton.ancestors(int(o)) if a in driven or a == foot) for o in owners]
    )
    offsets = rot.quat_apply(rot.quat_conjugate(r0[anchors]), points - p0[anchors])
    ball = far if toes is None else int(np.argmin(np.linalg.norm(points - p0[toes], axis=1)))
    return FootPoints(foot, anchors, offsets, ball)


def place(points: FootPoints, posed: WorldPose) -> np.ndarray:
    """(F, P, 3) the foot's points, from the anchors' world transforms in ``posed``."""
    out = []
    for anchor, offset in zip(points.anchors, points.offsets, strict=True):
        out.append(posed.pos[int(anchor)] + rot.quat_apply(posed.rot[int(anchor)], offset))
    return np.stack(out, axis=1)
