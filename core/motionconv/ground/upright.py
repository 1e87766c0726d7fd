"""Which way a skeleton stands: its up axis, read off the rest pose (the head above the
feet), for files whose up axis no header gives (video2bvh's Z-up BVH, estimators' arrays).

The head is the head role's joint, else the highest point of the neck's (or chest's)
subtree that is not an arm, End Sites included (video2bvh's head is the neck's End Site);
the feet are the two foot roles' points. The up axis is the world axis (with its sign)
closest to the direction from the feet to the head, when that direction is clearly along
one axis; a figure lying or leaning in its rest pose says nothing.
"""

from __future__ import annotations

import numpy as np

from ..body.roles import match_roles
from ..model import Motion, Skeleton, ops
from ..model import rotations as rot

AXES = {"+X": (1, 0, 0), "-X": (-1, 0, 0), "+Y": (0, 1, 0), "-Y": (0, -1, 0)}
AXES.update({"+Z": (0, 0, 1), "-Z": (0, 0, -1)})
CLEAR = 0.8  # the cosine the feet-to-head direction must reach with an axis to name it


def _points_under(skeleton: Skeleton, top: int, skip: set[int]) -> np.ndarray:
    """Rest positions (N, 3) of ``top``'s subtree (End Sites included), less the
    subtrees of ``skip``."""
    rot_w, pos_w = ops.rest_world(skeleton)
    mask = ops.subtree_mask(skeleton, [top])
    for j in skip:
        mask &= ~ops.subtree_mask(skeleton, [j])
    points = [pos_w[mask]]
    if len(skeleton.tip_parents):
        tips = np.flatnonzero(mask[skeleton.tip_parents])
        parents = skeleton.tip_parents[tips]
        points.append(pos_w[parents] + rot.quat_apply(rot_w[parents], skeleton.tip_offsets[tips]))
    return np.concatenate(points)


def rest_up(skeleton: Skeleton, declared: dict[str, str] | None = None) -> np.ndarray | None:
    """(3,) the unit direction from the rest pose's feet to its head; None without a
    head (or neck or chest) and both feet."""
    roles = match_roles(skeleton, declared).roles
    feet = [roles.get(f"{side}Foot") for side in ("left", "right")]
    top = next((roles[r] for r in ("head", "neck", "chest") if r in roles), None)
    if top is None or None in feet:
        return None
    arm_roles = ("leftShoulder", "rightShoulder", "leftUpperArm", "rightUpperArm")
    arms = {roles[r] for r in arm_roles if r in roles} - {top}
    pos = ops.rest_world(skeleton)[1]
    base = pos[feet].mean(axis=0)
    cloud = _points_under(skeleton, top, arms)
    head = cloud[int(np.argmax(np.linalg.norm(cloud - base, axis=-1)))]
    along = head - base
    size = float(np.linalg.norm(along))
    return along / size if size > 1e-9 else None


def up_axis(skeleton: Skeleton, declared: dict[str, str] | None = None) -> str | None:
    """ "+Y", "+Z", "-X", ...: the axis the rest pose stands along; None where it does not
    say (no head or feet, or no axis within CLEAR of the feet-to-head direction)."""
    up = rest_up(skeleton, declared)
    if up is None:
        return None
    name, axis = max(AXES.items(), key=lambda item: float(np.dot(item[1], up)))
    return name if float(np.dot(axis, up)) >= CLEAR else None


def stood_up(motion: Motion, axis: str) -> Motion:
    """``motion`` turned so that its ``axis`` ("+Z", ...) points along +Y: every root's
    rotation and translation turned by the one rotation that does it (about X for ±Z, about
    Z for ±X, half a turn for -Y), the rest pose and the joints below kept."""
    if axis == "+Y":
        return motion
    turn = {
        "+Z": rot.axis_angle_to_quat(np.array([1.0, 0.0, 0.0]), -np.pi / 2),
        "-Z": rot.axis_angle_to_quat(np.array([1.0, 0.0, 0.0]), np.pi / 2),
        "+X": rot.axis_angle_to_quat(np.array([0.0, 0.0, 1.0]), np.pi / 2),
        "-X": rot.axis_angle_to_quat(np.array([0.0, 0.0, 1.0]), -np.pi / 2),
        "-Y": rot.axis_angle_to_quat(np.array([1.0, 0.0, 0.0]), np.pi),
    }[axis]
    roots = np.flatnonzero(motion.skeleton.parents < 0)
    rotations = motion.rotations.copy()
    translations = motion.translations.copy()
    rotations[:, roots] = rot.normalize(rot.quat_multiply(turn, rotations[:, roots]))
    translations[:, roots] = rot.quat_apply(turn, translations[:, roots])
    return motion.replace(rotations=rotations, translations=translations)
