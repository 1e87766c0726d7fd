"""Any motion put on a humanoid as VMC sends it: each HumanBodyBones bone's local pose,
frame by frame, in Unity's axes.

The humanoid is the VRM avatar given (its own bones and rest: a receiver holding the same
avatar shows the source's pose exactly), or, without one, a VRM 0.x-style normalized
humanoid made from the source's own proportions: one joint per humanoid bone the source
has, at the source's rest positions straightened into a T-pose (arms and hands straight
out to the sides, legs straight down), every rest rotation the identity. A receiver's
avatar stands in a T-pose when it is sent no rotation, so a source whose rest is an A-pose
(or has bent knees) still shows its arms and legs where the source has them. The source is
retargeted onto it, fingers, toes and eyes included. Arrays over all frames; loops run over
the bones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import motionconv
from motionconv import Motion, Skeleton, ops
from motionconv.plugin_api import (
    HUMANOID_BONES_KEY,
    HUMANOID_KEY,
    humanoid_roles,
    parent_role,
)
from motionconv.plugin_api import rotations as rot

from .protocol import BODY_ROLES, BONE_OF_ROLE, humanoid_meta, to_unity


@dataclass(frozen=True)
class Performance:
    """What ``play`` sends: the bones (HumanBodyBones names), per frame (F, B, 3) and
    (F, B, 4) local positions and rotations in Unity's axes (the hips' relative to the
    avatar's root), the take's rate, and the humanoid motion they come from (the model's
    axes: what our forward kinematics says the receiver shows)."""

    bones: tuple[str, ...]
    positions: np.ndarray
    rotations: np.ndarray
    fps: float
    motion: Motion

    @property
    def frame_count(self) -> int:
        return len(self.positions)


# The bones a VRM T-pose holds straight: (role, the role it points at, which way).
T_POSE = tuple(
    (f"{side}{bone}", f"{side}{toward}", way)
    for side in ("left", "right")
    for bone, toward, way in (
        ("UpperArm", "LowerArm", "out"),
        ("LowerArm", "Hand", "out"),
        ("Hand", "MiddleProximal", "out"),
        ("UpperLeg", "LowerLeg", "down"),
        ("LowerLeg", "Foot", "down"),
    )
)


DOWN = np.array([0.0, -1.0, 0.0])


def normalized_humanoid(motion: Motion) -> Skeleton:
    """A VRM 0.x-style humanoid with the source's proportions: its humanoid bones at the
    source's rest positions in a T-pose, named as HumanBodyBones, every rest rotation the
    identity."""
    roles = humanoid_roles(motion.skeleton, motion.meta)
    if "hips" not in roles:
        raise motionconv.MotionConvError(
            f"{motion.meta.get('source_path', 'the motion')}: no humanoid hips found; "
            "play needs a humanoid (give --rig, or a mapping the retargeter knows)"
        )
    rest, tips, _ = t_posed(motion.skeleton, roles)
    order = list(roles)
    parents = np.array([-1 if r == "hips" else order.index(parent_role(r, roles)) for r in order])
    at = rest[[roles[r] for r in order]]
    offsets = at - np.where(parents[:, None] >= 0, at[np.maximum(parents, 0)], 0.0)
    tip_parents, tip_offsets = _ends(motion.skeleton, [roles[r] for r in order], at, rest, tips)
    return Skeleton(
        names=tuple(BONE_OF_ROLE[r] for r in order),
        parents=parents,
        rest_translations=offsets,
        rest_rotations=np.tile([0.0, 0.0, 0.0, 1.0], (len(order), 1)),
        tip_parents=tip_parents,
        tip_offsets=tip_offsets,
    )


def t_posed(source: Skeleton, roles: dict[str, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The source's rest positions (J, 3) and end sites (T, 3), every T_POSE bone the
    source has turned (with everything under it) to point straight out to its side or
    straight down: the body's sides are from its upper legs (or upper arms), up is +Y.
    And per joint (J, 4) how its bones were turned: the turns at it and above it."""
    r0, rest = ops.rest_world(source)
    rest = rest.copy()
    tips = rest[source.tip_parents] + rot.quat_apply(r0[source.tip_parents], source.tip_offsets)
    turned = rot.identity_quaternions((source.joint_count,))
    sides = [p for p in ("UpperLeg", "UpperArm") if {f"left{p}", f"right{p}"} <= set(roles)]
    if not sides:
        return rest, tips, turned
    pair = sides[0]
    left = rest[roles[f"left{pair}"]] - rest[roles[f"right{pair}"]]
    left[1] = 0.0
    if np.linalg.norm(left) < 1e-9:
        return rest, tips, turned
    left /= np.linalg.norm(left)
    for bone, toward, way in T_POSE:
        if bone not in roles or toward not in roles:
            continue
        joint, target = roles[bone], roles[toward]
        aim = DOWN if way == "down" else (left if bone.startswith("left") else -left)
        turn = rot.shortest_arc(rest[target] - rest[joint], aim)
        moved = ops.subtree_mask(source, [joint])
        rest[moved] = rest[joint] + rot.quat_apply(turn, rest[moved] - rest[joint])
        turned[moved] = rot.quat_multiply(turn, turned[moved])
        carried = moved[source.tip_parents]
        tips[carried] = rest[joint] + rot.quat_apply(turn, tips[carried] - rest[joint])
    return rest, tips, turned


def _ends(
    source: Skeleton, joints: list[int], at: np.ndarray, rest: np.ndarray, tips: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """End sites for the humanoid's bones: under each, the source's farthest and lowest
    rest points (``rest`` joints and ``tips`` end sites, T-posed) that no other humanoid
    bone carries (a foot's toes and toe tip where the humanoid has no toes, the head's top),
    so the humanoid's feet reach the floor and its bones their ends as the source's do."""
    points, owners = [rest], [np.arange(source.joint_count)]
    if len(source.tip_parents):
        points.append(tips)
        owners.append(source.tip_parents)
    cloud, owner = np.concatenate(points), np.concatenate(owners)
    carrier = np.full(source.joint_count, -1)  # which humanoid bone carries each joint
    for k, joint in enumerate(joints):
        carrier[ops.subtree_mask(source, [joint])] = k  # deeper bones come later: win
    parents, offsets = [], []
    for k in range(len(joints)):
        mine = np.flatnonzero(carrier[owner] == k)
        mine = mine[np.linalg.norm(cloud[mine] - at[k], axis=1) > 1e-9]
        if not len(mine):
            continue
        far = mine[np.argmax(np.linalg.norm(cloud[mine] - at[k], axis=1))]
        low = mine[np.argmin(cloud[mine, 1])]
        for point in dict.fromkeys([int(far), int(low)]):
            parents.append(k)
            offsets.append(cloud[point] - at[k])
    return np.array(parents, dtype=np.int64), np.array(offsets).reshape(-1, 3)


def on_humanoid(motion: Motion, rig: Motion | None = None) -> Motion:
    """``motion`` retargeted onto the avatar ``rig`` (a Motion read from a VRM, or any
    humanoid rig: its planted feet held by the retarget's leg IK), or onto its own
    normalized humanoid (bone directions alone: the source's joint positions exactly);
    every humanoid bone both have is paired (fingers, toes, eyes), not only the
    retargeter's body roles."""
    if rig is None:
        return own_humanoid(motion)
    ours = humanoid_roles(motion.skeleton, motion.meta)
    theirs = humanoid_roles(rig.skeleton, rig.meta)
    pairs = {
        motion.skeleton.names[ours[r]]: rig.skeleton.names[theirs[r]]
        for r in ours
        if r in theirs and r not in BODY_ROLES and r != "upperChest"
    }
    out = motionconv.retarget(motion, rig, pairs or None)
    return out.replace(meta={**out.meta, **_declared(rig)})


def own_humanoid(motion: Motion) -> Motion:
    """``motion`` on its own normalized humanoid, as it is: each humanoid bone takes its
    source joint's world turn from rest (less the T-pose's turn of its bones), and the
    hips the source's hips' position, so every humanoid joint stands where the source's
    does (exactly, where the source's joints between two humanoid bones hold their rest:
    a Mixamo rig's). Where they do not (ARKit's seven spine joints under three humanoid
    ones), a bone with one humanoid child is swung onto the source's chord to it. No
    retarget, and no planted-foot IK, which would only move the feet."""
    source = motion.skeleton
    skeleton = normalized_humanoid(motion)
    roles = humanoid_roles(source, motion.meta)
    _, _, turned = t_posed(source, roles)
    joints = np.array(list(roles.values()))
    world_pos, world_rot = ops.forward_kinematics(motion)
    r0 = ops.rest_world(source)[0]
    world = rot.quat_multiply(
        world_rot[:, joints], rot.quat_conjugate(rot.quat_multiply(turned[joints], r0[joints]))
    )
    at = world_pos[:, joints]
    parents = skeleton.parents
    for k in range(len(joints)):
        children = np.flatnonzero(parents == k)
        if len(children) != 1:
            continue
        c = int(children[0])
        carried = rot.quat_apply(world[:, k], skeleton.rest_translations[c])
        world[:, k] = rot.quat_multiply(rot.shortest_arc(carried, at[:, c] - at[:, k]), world[:, k])
    up = np.maximum(parents, 0)
    local = rot.quat_multiply(rot.quat_conjugate(world[:, up]), world)
    local[:, parents < 0] = world[:, parents < 0]
    translations = np.broadcast_to(skeleton.rest_translations, at.shape).copy()
    translations[:, parents < 0] = at[:, parents < 0]
    valid = None if motion.valid is None else motion.valid[:, joints]
    meta = {**humanoid_meta(skeleton.names), "units": motion.meta.get("units", "m")}
    return Motion(
        skeleton=skeleton,
        fps=motion.fps,
        rotations=rot.normalize(local),
        translations=translations,
        times=motion.times,
        valid=valid,
        meta=meta,
    )


def _declared(rig: Motion) -> dict:
    """What the result keeps of the rig's meta: its humanoid bones and its units (the
    result stands on the rig's skeleton)."""
    keys = (HUMANOID_KEY, HUMANOID_BONES_KEY, "units")
    return {k: rig.meta[k] for k in keys if k in rig.meta}


def perform(humanoid: Motion) -> Performance:
    """The local poses VMC sends of a humanoid motion: each bone relative to its nearest
    humanoid parent bone (the hips to the world, the avatar's root at the origin)."""
    roles = humanoid_roles(humanoid.skeleton, humanoid.meta)
    world_pos, world_rot = ops.forward_kinematics(humanoid)
    frames, count = humanoid.frame_count, len(roles)
    positions, rotations = np.zeros((frames, count, 3)), np.zeros((frames, count, 4))
    for k, (role, joint) in enumerate(roles.items()):
        up = parent_role(role, roles)
        if up is None:
            positions[:, k], rotations[:, k] = world_pos[:, joint], world_rot[:, joint]
            continue
        inverse = rot.quat_conjugate(world_rot[:, roles[up]])
        rotations[:, k] = rot.quat_multiply(inverse, world_rot[:, joint])
        positions[:, k] = rot.quat_apply(inverse, world_pos[:, joint] - world_pos[:, roles[up]])
    # the model is in metres whatever unit its file was in (meta "units" is the file's)
    positions, rotations = to_unity(positions, rot.normalize(rotations))
    bones = tuple(BONE_OF_ROLE[r] for r in roles)
    return Performance(bones, positions, rotations, humanoid.fps, humanoid)
